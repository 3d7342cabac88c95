"""The method itself (paper section 3 and 6.3): pure Python/numpy, no torch, lerobot or mujoco.

Nothing here reads a clock, a file, a port or a simulator: controllers are fed samples and
return commands. See docs/method.md for each equation beside the function computing it.
"""

from .certificate import Certificate, FloorParts, certified_floor
from .config import ControllerConfig
from .controller import GraspController
from .detector import ContactDetector, threshold_from_noise
from .detector_config import DetectorConfig, StiffnessFitConfig
from .estimate import certified_true_strain, force_proxy, is_certified, stop_force, strain_estimate
from .faults import FaultCode
from .fixed_force import FixedForceController
from .floor import FloorCheck, FloorError, check_floor, detection_floor
from .spec import EPSILON_MAX, GraspSpec
from .state import GraspState, Phase
from .stiffness_fit import StiffnessFit
from .strain import HOLD_LAWS, StrainController

__all__ = [
    "EPSILON_MAX",
    "HOLD_LAWS",
    "Certificate",
    "ContactDetector",
    "ControllerConfig",
    "DetectorConfig",
    "FaultCode",
    "FixedForceController",
    "FloorCheck",
    "FloorError",
    "FloorParts",
    "GraspController",
    "GraspSpec",
    "GraspState",
    "Phase",
    "StiffnessFit",
    "StiffnessFitConfig",
    "StrainController",
    "certified_floor",
    "certified_true_strain",
    "check_floor",
    "detection_floor",
    "force_proxy",
    "is_certified",
    "stop_force",
    "strain_estimate",
    "threshold_from_noise",
]
