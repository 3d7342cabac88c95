"""Per-trial metrics of the simulation study (paper section 4.3), pure numpy.

Strains are fractions here (the trial reports percent). r_hook = F / (k D) is the
simulation's ground-truth strain: the Hookean inversion of the solver's contact force.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

STOP_WINDOW_TICKS = 10  # strain at stop: median over the last 10 of the hold ticks
DAMAGE_STRAIN = 0.015
DAMAGE_TICKS = 5


def _as_1d(name: str, values: np.ndarray, min_len: int = 1) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1 or arr.size < min_len:
        raise ValueError(
            f"{name} has shape {arr.shape}; accepted: a 1-D series of >= {min_len} samples"
        )
    return arr


def strain_at_stop(hold_strain: np.ndarray, window: int = STOP_WINDOW_TICKS) -> float:
    """Settled strain: median r_hook over the last `window` ticks of the post-commit hold.

    The median rejects single-tick contact-solver transients (paper 4.3).
    """
    arr = _as_1d("hold_strain", hold_strain, window)
    return float(np.median(arr[-window:]))


def carried_strain(top_hold_strain: np.ndarray) -> float:
    """Median r_hook over the top-of-lift hold: the strain the object is carried at."""
    return float(np.median(_as_1d("top_hold_strain", top_hold_strain)))


def longest_run_above(strain: np.ndarray, threshold: float) -> int:
    """Length of the longest run of consecutive ticks with strain strictly above threshold."""
    above = _as_1d("strain", strain) > threshold
    if not above.any():
        return 0
    # run lengths from the edges of the boolean mask
    edges = np.diff(np.concatenate([[0], above.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)
    return int((ends - starts).max())


def is_damaged(
    strain: np.ndarray, threshold: float = DAMAGE_STRAIN, min_ticks: int = DAMAGE_TICKS
) -> bool:
    """Damage: r_hook above `threshold` (1.5 %) for at least `min_ticks` (5) consecutive ticks."""
    if not (np.isfinite(threshold) and threshold > 0):
        raise ValueError(f"threshold={threshold!r} is invalid; accepted: a strain fraction > 0")
    if not (isinstance(min_ticks, int | np.integer) and min_ticks >= 1):
        raise ValueError(f"min_ticks={min_ticks!r} is invalid; accepted: an integer >= 1")
    return longest_run_above(strain, threshold) >= min_ticks


@dataclass(frozen=True)
class SuccessCriteria:
    """End-state slip check at the top of the lift (paper 4.3, simulation)."""

    min_rise_fraction: float = 0.5  # the cube rose at least half the gripper's rise
    slip_tolerance_m: float = 0.005  # cube-gripper offset change over the lift
    settled_speed_m_s: float = 0.005  # cube speed over the last ticks of the top hold
    settle_ticks: int = 5

    def __post_init__(self) -> None:
        for name in ("min_rise_fraction", "slip_tolerance_m", "settled_speed_m_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"SuccessCriteria.{name}={value!r} is invalid; expected > 0")
        if not (isinstance(self.settle_ticks, int) and self.settle_ticks >= 1):
            raise ValueError(
                f"SuccessCriteria.settle_ticks={self.settle_ticks!r} is invalid; expected >= 1"
            )


@dataclass(frozen=True)
class LiftOutcome:
    cube_rise_m: float
    gripper_rise_m: float
    slip_m: float  # |change of the cube's offset from the gripper| between lift start and end
    top_speed_m_s: float  # max cube speed over the last settle_ticks of the top hold
    success: bool


def lift_outcome(
    cube_pos: np.ndarray,
    gripper_pos: np.ndarray,
    cube_speed: np.ndarray,
    criteria: SuccessCriteria | None = None,
) -> LiftOutcome:
    """Grasp success from positions at lift start and at the end of the top hold.

    cube_pos, gripper_pos: (2, 3) world positions [lift start, end of top hold] (m);
    cube_speed: the cube's speed (m/s) per tick over the top hold.
    Success needs all three: the cube rose >= min_rise_fraction of the gripper's rise, its
    offset from the gripper changed by <= slip_tolerance_m, and it has settled.
    """
    c = criteria or SuccessCriteria()
    cube_pos = np.asarray(cube_pos, dtype=float)
    gripper_pos = np.asarray(gripper_pos, dtype=float)
    for name, arr in (("cube_pos", cube_pos), ("gripper_pos", gripper_pos)):
        if arr.shape != (2, 3):
            raise ValueError(f"{name} has shape {arr.shape}; accepted: (2, 3) [start, end] xyz")
    speed = _as_1d("cube_speed", cube_speed, c.settle_ticks)
    cube_rise = float(cube_pos[1, 2] - cube_pos[0, 2])
    gripper_rise = float(gripper_pos[1, 2] - gripper_pos[0, 2])
    if not gripper_rise > 0:
        raise ValueError(f"gripper_rise={gripper_rise!r} m; a lift must raise the gripper")
    slip = float(np.linalg.norm((cube_pos[1] - gripper_pos[1]) - (cube_pos[0] - gripper_pos[0])))
    top_speed = float(np.max(speed[-c.settle_ticks :]))
    ok = bool(
        np.all(np.isfinite(cube_pos))
        and cube_rise >= c.min_rise_fraction * gripper_rise
        and slip <= c.slip_tolerance_m
        and top_speed <= c.settled_speed_m_s
    )
    return LiftOutcome(cube_rise, gripper_rise, slip, top_speed, ok)


# -- why a grasp failed, and how much friction it had to spare ---------------------------------
GRAVITY_M_S2 = 9.81
EPS_REF_PCT = 1.4  # the bound's reference strain for the "holdable within the bound" margin
OUTCOMES = (
    "held",
    "aborted",  # a fault ended the close (the budget law's guard; e.g. a latch during the push)
    "never_latched",  # no contact latch: the close ran out of ticks without seeing contact
    "timed_out",  # latched but never committed within timeout_ticks, and then not held
    # the fixed pad carried no force at the lift: the push stopped or jammed short of it, or
    # the squeeze went into the table's friction instead of the fixed pad
    "not_gripped",
    "slipped_lift",  # the object slipped or stayed behind during the lift
    "dropped_shake",  # held through the lift, slipped or fell during the shake
    "not_still",  # held, but still moving at the end of the top hold (chatter, swinging)
)


def friction_margin(
    friction: float, grip_force_n: float, mass_kg: float, accel_m_s2: float
) -> float:
    """2 mu F / (m (g + a)): how many times the two pads' Coulomb friction covers the load.

    Above 1 a rigid grasp of force F holds the object against its weight and the peak
    acceleration a of the motion; below 1 it slips (sim/friction_probe.py checks the scene
    against this)."""
    return 2.0 * friction * grip_force_n / (mass_kg * (GRAVITY_M_S2 + accel_m_s2))


def classify_outcome(
    *,
    success: bool,
    aborted: bool,
    latched: bool,
    timed_out: bool,
    gripped: bool,
    slip_lift_m: float,
    slip_shake_m: float,
    rise_ok: bool,
    slip_tolerance_m: float,
) -> str:
    """The first reason in OUTCOMES that explains the trial (\"held\" when it succeeded)."""
    if success:
        return "held"
    if aborted:
        return "aborted"
    if not latched:
        return "never_latched"
    if timed_out:
        return "timed_out"
    if not gripped:
        return "not_gripped"
    if not rise_ok or not slip_lift_m <= slip_tolerance_m:
        return "slipped_lift"
    if not slip_shake_m <= slip_tolerance_m:
        return "dropped_shake"
    return "not_still"
