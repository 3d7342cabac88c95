"""One audited grasp (`GraspAudit`) and how it is read off the telemetry (`AuditSettings`)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from lerobot_dsgrasp.control.validation import (
    check_types,
    require_in_range,
    require_int_in_range,
)

from .checks import BROKEN, HELD
from .recorded import FROM_MANIFEST


@dataclass
class AuditSettings:
    """How the metrics and checks are read off a grasp (paper 4.3 defaults)."""

    hold_ticks: int = 20  # settled values: median over the last settle_ticks of this hold
    settle_ticks: int = 10
    # No commit within this many closing ticks, counted as the controller counts them
    # (GraspController.step): rejected samples and a warm-up taken at rest do not count.
    timeout_ticks: int = 500
    damage_strain_pct: float = 1.5
    damage_ticks: int = 5  # persistence of the damage and true-bound rules
    # A hold may still move the stored goal by float32 rounding; anything larger closes.
    goal_tolerance: float = 1e-3  # gripper units
    # A request passed through unbounded counts when it lies this far beyond the jaw.
    pass_through_margin: float = 1.0  # gripper units
    # A "grasp" without contact in which the jaw closed less than this is skipped: the gate
    # also engages when a jaw resting a hair more open than its goal reads as a close request.
    idle_closing_mm: float = 0.5
    # The travel and net checks allow the jaw this much besides one goal tick and one slow
    # tick of the recorded controller (the net's own base tolerance, control/config.py).
    travel_tolerance_mm: float = 0.05
    # Without a calibrated rest level, a baseline this many noise sigmas from the dataset's
    # median baseline (3 grasps or more) is implausible.
    baseline_outlier_sigma: float = 6.0
    # Judge every grasp by the hardware checks, even where the simulation's ground truth is
    # recorded (it is still reported): a rehearsal of the hardware audit in simulation.
    hardware_rule: bool = False
    # On hardware, a hold whose windowed r_hat stays above epsilon by the noise margin this
    # many ticks in a row is an `external load` (audit/checks.py), as the damage rule counts.
    external_load_ticks: int = 5

    def __post_init__(self) -> None:
        check_types(self, AuditSettings, "settings.")
        require_int_in_range("settings.settle_ticks", self.settle_ticks, 1, 10_000)
        require_int_in_range("settings.hold_ticks", self.hold_ticks, self.settle_ticks, 100_000)
        require_int_in_range("settings.timeout_ticks", self.timeout_ticks, 1, 10**6)
        require_in_range("settings.damage_strain_pct", self.damage_strain_pct, 0.0, 100.0, "%")
        require_int_in_range("settings.damage_ticks", self.damage_ticks, 1, 10_000)
        require_int_in_range("settings.external_load_ticks", self.external_load_ticks, 1, 10**5)
        require_in_range("settings.goal_tolerance", self.goal_tolerance, 0.0, 10.0, "units")
        require_in_range(
            "settings.pass_through_margin", self.pass_through_margin, 0.0, 100.0, "units"
        )
        require_in_range("settings.idle_closing_mm", self.idle_closing_mm, 0.0, 50.0, "mm")
        require_in_range(
            "settings.travel_tolerance_mm", self.travel_tolerance_mm, 0.0, 10.0, "mm", False
        )
        require_in_range(
            "settings.baseline_outlier_sigma", self.baseline_outlier_sigma, 0.0, 1000.0
        )


@dataclass
class GraspAudit:
    """One grasp. Strains in percent; ticks from the grasp's first frame; None = never."""

    episode: int
    grasp: int  # index of the grasp within its episode; -1: the episode had none
    start_frame: int
    n_ticks: int  # frames of the grasp
    epsilon_pct: float
    contact_tick: int | None
    commit_tick: int | None
    timeout: bool
    released_before_commit: bool
    peak_r_hat_pct: float
    settled_r_hat_pct: float  # median over the settle window (see settled_from)
    settled_from: str  # "hold": after commit; "end": no commit, last ticks of the grasp
    grip_force_n: float  # F_hat over the settle window
    grip_effort: float  # effort above the baseline I0 over the settle window, sensor units
    baseline_effort: float  # I0: the controller's recorded one, else the warm-up mean
    closed_past_epsilon_ticks: int  # the paper's command rule (3.4), whatever the law
    n_faults: int  # rejected samples
    verdict: str = HELD  # held | broken | external load | no grasp (audit/checks.py)
    reasons: list[str] = field(default_factory=list)  # the failed checks behind "broken"
    checks: list[dict] = field(default_factory=list)
    faults: list[str] = field(default_factory=list)  # fault codes by name, first seen first
    aborted: bool = False  # a fault ended the close before the latch
    law: str = "unknown"  # budget | paper | fixed | off | unknown
    close_dir: float = -1.0
    close_dir_source: str = FROM_MANIFEST
    noise_sigma: float | None = None  # the recorded controller's, for the baseline check
    k_min_d: float | None = None  # F_hat / r_hat: the k_min * D the estimate used, N
    relief_events: int = 0  # hold relief acts (control/relief.py)
    arm_hold_events: int = 0  # the arm's hold's stops (gripper/arm_hold.py)
    true_peak_pct: float | None = None
    true_settled_pct: float | None = None
    true_above_epsilon: bool | None = None  # true strain > epsilon for >= damage_ticks ticks
    damage: bool | None = None  # true strain > damage line for >= damage_ticks ticks
    notes: list[str] = field(default_factory=list)

    @property
    def violation(self) -> bool:
        return self.verdict == BROKEN

    @property
    def bound_held(self) -> bool:
        return self.verdict != BROKEN

    def as_dict(self) -> dict:
        d = asdict(self)
        d["violation"] = self.violation
        return {k: _plain(v) for k, v in d.items()}


def _plain(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, np.generic):
        return v.item()
    return v
