"""What a trial records: `TrialResult` (the config plus what was measured) and the per-tick
recorder behind its trace."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .trial_config import CONTROL_PERIOD_S, TrialConfig

if TYPE_CHECKING:
    from lerobot_dsgrasp.control import GraspController

    from .scene import GraspScene

# trace["segment"] codes, in the order a trial runs them
CLOSING, HOLD, LIFT, SHAKE, TOP_HOLD = 0, 1, 2, 3, 4


@dataclass
class TrialResult(TrialConfig):
    """The config's fields plus what the trial measured.

    Strains are percent. Ticks are 50 Hz control ticks counted from the start of closing;
    -1 means "never happened". Values that could not be measured (for example carried strain
    of a trial that timed out before the lift) are NaN.
    """

    cube_diameter_mm: float = float("nan")  # the D actually used (drawn when diameter_mm=None)
    success: bool = False
    strain_at_stop_pct: float = float("nan")
    carried_strain_pct: float = float("nan")
    damage: bool = False
    timeout: bool = False
    grip_force_n: float = float("nan")  # true pad-cube force at the end of closing
    closing_time_s: float = float("nan")
    contact_tick: int = -1
    commit_tick: int = -1
    peak_strain_pct: float = float("nan")
    cube_rise_mm: float = float("nan")
    gripper_rise_mm: float = float("nan")
    gap_change_mm: float = float("nan")
    cube_speed_top_mm_s: float = float("nan")
    n_faults: int = 0
    aborted: bool = False  # the budget law aborted the close before a latch
    push_tick: int = -1  # a latch wider than the object started a push here (budget law)
    certified_floor_pct: float | None = None  # the budget law's certified floor at this D
    floor_pct: float = float("nan")  # detection floor at this k, D, v (strain method only)
    # epsilon below the controller's certified floor (over [k_min, k_max], at this D): allowed,
    # not certified
    below_floor: bool = False
    # -- the drawn object and motion (sim/draws.py; the fixed values on the paper preset) --
    object_family: str = "cube"
    object_length_mm: float = float("nan")  # across the jaws
    object_mass_kg: float = float("nan")
    pad_friction: float = float("nan")
    table_friction_used: float = float("nan")
    opening_used_mm: float = float("nan")
    push_mm: float = float("nan")  # how far the moving pad pushes it before the fixed pad
    lift_peak_accel_m_s2: float = float("nan")
    shake_peak_accel_m_s2: float = 0.0  # at the grasp centre
    # -- outcome (sim/metrics.py OUTCOMES) and margins --
    outcome: str = ""
    fault_code: int = 0  # control.FaultCode at the end of the trial (budget law; 0 = none)
    slip_lift_mm: float = float("nan")  # object-gripper offset change at the end of the lift
    slip_shake_mm: float = float("nan")  # ... at the end of the shake (= lift without one)
    hold_force_n: float = float("nan")  # median true squeeze force over the hold's last 10
    # 2 mu F / (m (g + a)) at hold_force_n, a = the lift's peak acceleration (the shake's is
    # mostly across gravity, in the plane of the pads, and is reported on its own)
    grip_margin: float = float("nan")
    # the same at the bound's force eps_ref k_min D (eps_ref = 1.4 %): "holdable within the
    # bound", independent of the trial's epsilon
    bound_margin: float = float("nan")
    # push phase: the tick the fixed pad first carries force, the moving pad's peak force
    # before it, and whether the contact latch fired before it (a latch during the push)
    fixed_contact_tick: int = -1
    push_force_peak_n: float = float("nan")
    latched_during_push: bool = False
    arm_torque_peak_frac: float = float("nan")  # largest arm actuator force / its range
    sim_time_s: float = float("nan")  # simulated time of the whole trial (for cost figures)
    trace: dict[str, np.ndarray] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        pass  # a result: its config was checked when the trial was built (a controller build)

    def as_row(self) -> dict[str, Any]:
        """All fields but the trace, as plain Python scalars (None stays None)."""
        row: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            if f.name == "trace":
                continue
            value = getattr(self, f.name)
            if isinstance(value, np.generic):
                value = value.item()
            row[f.name] = value
        return row


class Recorder:
    """Per-tick samples as Python lists (cheap to append), arrays at the end."""

    KEYS = (
        "segment",
        "phase",
        "gap_m",
        "effort",
        "command_m_s",
        "r_hat",
        "f_hat_n",
        "force_n",
        "force_fixed_n",
        "force_moving_n",
        "r_hook",
        "cube_z_m",
        "gripper_z_m",
    )

    def __init__(self, full: bool, scene: GraspScene):
        """One trial's recorder; `scene` already reset for it (its object is this trial's)."""
        self.full = full
        self.scene = scene
        obj = scene.obj
        # GraspScene.true_strain's divisor, formed once as it forms it (the same float)
        self._kd = obj.k_n_per_m * obj.diameter_m
        self.r_hook: list[float] = []
        self.force: list[float] = []
        self.cols: dict[str, list[float]] = {k: [] for k in self.KEYS} if full else {}

    def add(self, ctrl: GraspController, segment: int) -> None:
        scene = self.scene
        fixed, moving = scene.pad_forces
        force = 0.5 * (fixed + moving)  # GraspScene.force_n, inlined: this runs every tick
        r = force / self._kd
        self.r_hook.append(r)
        self.force.append(force)
        if not self.full:
            return
        s = ctrl.state
        c = self.cols
        c["segment"].append(segment)
        c["phase"].append(int(s.phase))
        c["gap_m"].append(s.gap_m)
        c["effort"].append(s.effort)
        c["command_m_s"].append(s.command)
        c["r_hat"].append(s.r_hat)
        c["f_hat_n"].append(s.f_hat)
        c["force_n"].append(force)
        c["force_fixed_n"].append(fixed)
        c["force_moving_n"].append(moving)
        c["r_hook"].append(r)
        c["cube_z_m"].append(float(scene.object_pos[2]))
        c["gripper_z_m"].append(float(scene.grasp_center_pos[2]))

    def arrays(self) -> dict[str, np.ndarray]:
        out = {k: np.asarray(v) for k, v in self.cols.items()}
        out["t_s"] = np.arange(len(self.r_hook)) * CONTROL_PERIOD_S
        return out
