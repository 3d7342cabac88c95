"""The checks behind a grasp's verdict, and the one rule that turns them into it.

A grasp's verdict is `held`, `broken` or (an episode without any grasp) `no grasp`; a
violation is a `broken` grasp, nothing else. The table, the PNG titles, the summary,
`--fail_on_violation` and `dsgrasp-demo` all read `GraspAudit.verdict`, so they cannot
disagree. The rule:

- **in simulation** (the episode carries the ground truth `dsgrasp.true_strain`): broken iff
  the true strain was above the epsilon in force for `damage_ticks` (5) consecutive ticks
  during the grasp. The hardware checks below are still run and a failing one is reported,
  but the truth decides;
- **on hardware** (no ground truth): broken iff a decisive check failed:
  - `travel` (the certified controller, hold law `budget`): after the contact latch the jaw
    never closed further than the strain budget granted at the latch (`dsgrasp.budget_mm`),
    plus the jaw's lag, one goal tick and `travel_tolerance_mm`;
  - `net` (budget law): the jaw never closed below the geometric net D (1 - epsilon) less its
    tolerance (needs the recorded controller settings for D);
  - `command` (the paper's law, the fixed-force baselines, `controller: off`): no closing
    command while r_hat was at or above epsilon, and no request passed through to a goal
    beyond the jaw (paper 3.4); the budget law may re-close under its budget, so it does not
    apply there;
  - `baseline`: the grasp's I0 is inside the calibrated rest level +- allowance (or, without a
    calibration, within `baseline_outlier_sigma` noise sigmas of the dataset's median I0);
  - `r_hat rose`: once the jaw had closed, over the close's last `settle_ticks` ticks r_hat
    was not stuck at 0 with the effort below the baseline (a wrong `effort_sign`), and the
    effort did not repeat one value exactly (a frozen reading); not decisive for a close a
    fault aborted (the abort reopened the jaw).

Fault codes (`dsgrasp.fault_code`) are reported by name and reason; an abort is a safe
outcome, not a violation.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from lerobot_dsgrasp.control import Phase
from lerobot_dsgrasp.control.faults import ABORTS, FaultCode
from lerobot_dsgrasp.sim.metrics import longest_run_above

from .recorded import RecordedRobot

HELD, BROKEN, NO_GRASP = "held", "broken", "no grasp"
# On hardware: no check failed, but the hold read a load from outside the jaw (the arm
# pressed, dragged or twisted the object): what the bound covers is the gripper's own squeeze.
EXTERNAL_LOAD = "external load"
VERDICTS = (HELD, BROKEN, EXTERNAL_LOAD, NO_GRASP)

TRUE_STRAIN = "true strain"
TRAVEL = "travel"
NET = "net"
COMMAND = "command"
BASELINE = "baseline"
R_HAT_ROSE = "r_hat rose"

VERDICT_LEGEND = (
    "verdict: broken = in simulation the true strain above epsilon for >= {ticks} ticks in "
    "the grasp; on hardware a failed check (travel past the strain budget, below the net, a "
    "closing command at r_hat >= epsilon for non-budget laws, an implausible baseline, r_hat "
    "stuck at 0); external load = on hardware, no check failed but the hold's windowed r_hat "
    "stayed above epsilon by the noise margin (a load from outside the jaw); held otherwise; "
    "violation = broken"
)


@dataclass
class Check:
    name: str
    passed: bool | None  # None: does not apply, or the recording cannot tell
    detail: str
    decisive: bool = True

    def as_dict(self) -> dict:
        return asdict(self)


def decide(checks: list[Check], has_truth: bool) -> tuple[str, list[str]]:
    """(verdict, the failed checks that made it broken)."""
    if has_truth:
        deciding = [c for c in checks if c.name == TRUE_STRAIN]
    else:
        deciding = [
            c for c in checks if (c.decisive or c.name == EXTERNAL_LOAD) and c.name != TRUE_STRAIN
        ]
    failed = [c for c in deciding if c.passed is False and c.name != EXTERNAL_LOAD]
    if failed:
        return BROKEN, [f"{c.name}: {c.detail}" for c in failed]
    loaded = [c for c in deciding if c.name == EXTERNAL_LOAD and c.passed is False]
    return (EXTERNAL_LOAD if loaded else HELD), [f"{c.name}: {c.detail}" for c in loaded]


def external_load_check(
    r_hat: np.ndarray, eps: np.ndarray, phase: np.ndarray, margin: float | None, window: int,
    ticks: int,
) -> Check:  # fmt: skip
    """The hold's windowed r_hat above epsilon by the certificate's noise margin (the one hold
    relief acts on, control/relief.py) for `ticks` ticks in a row: a load from outside the jaw.
    The bound covers what the gripper's own travel does; on hardware this is its own verdict."""
    if margin is None:
        return Check(EXTERNAL_LOAD, None, "the controller's noise settings were not recorded")
    held = phase == Phase.HOLD
    if held.sum() < window:
        return Check(EXTERNAL_LOAD, None, "no hold long enough to tell")
    r = np.where(np.isfinite(r_hat), r_hat, 0.0)
    mean = np.convolve(r, np.ones(window) / window, mode="full")[: r.size]
    in_hold = np.convolve(held, np.ones(window), mode="full")[: r.size] >= window
    over = in_hold & (mean - margin > eps)
    run = longest_run_above(over.astype(float), 0.5)
    peak = float(np.max(mean[in_hold])) * 100
    text = (
        f"the hold's r_hat over {window} ticks peaked at {peak:.3g} %, above epsilon + the noise "
        f"margin {margin * 100:.2g} % for {run} consecutive tick(s)"
    )
    if run >= ticks:
        return Check(EXTERNAL_LOAD, False, text + ": a load from outside the jaw", decisive=False)
    return Check(EXTERNAL_LOAD, True, text, decisive=False)


def fault_codes(codes: np.ndarray) -> list[FaultCode]:
    seen = []
    for v in codes[np.isfinite(codes)]:
        c = int(round(v))
        if c and c not in seen:
            seen.append(c)
    return [FaultCode(c) if c in FaultCode._value2member_map_ else c for c in seen]


def aborted(codes: list, phase: np.ndarray) -> bool:
    return any(c in ABORTS for c in codes) or bool(np.any(phase == Phase.ABORTED))


def true_strain_check(true: np.ndarray, eps: np.ndarray, ticks: int) -> Check:
    ok = np.isfinite(true) & np.isfinite(eps)
    if not ok.any():
        return Check(TRUE_STRAIN, None, "no ground truth in the grasp")
    run = longest_run_above(np.where(ok, true - eps, -1.0), 0.0)
    peak = float(np.nanmax(true)) * 100
    text = f"true strain peaked at {peak:.3g} % (epsilon {float(np.nanmax(eps)) * 100:.3g} %)"
    if run >= ticks:
        return Check(TRUE_STRAIN, False, f"{text}, above epsilon for {run} consecutive ticks")
    return Check(TRUE_STRAIN, True, text + (f", above it for {run} tick(s) only" if run else ""))


def tolerance_mm(robot: RecordedRobot, base_mm: float) -> float:
    """What the jaw may move unasked: the base tolerance, one goal tick and one slow tick."""
    c = robot.control
    if c is None:
        return base_mm
    return base_mm + c.goal_resolution_mm + c.v_window_mm_s * c.control_period_s


def travel_check(
    gap: np.ndarray, budget: np.ndarray, contact: int | None, tol: float, carried: bool = False
) -> Check:
    """`carried`: the grasp was latched at the episode's first frame (the robot was not reset
    between episodes, and the grasp began in the one before)."""
    if contact is None:
        return Check(TRAVEL, None, "no contact latch: no budget was granted")
    if carried:
        # the gap the budget counts from is the latch's, in the episode before: a jaw that
        # relief held open at this frame and closed back reads as travel past the budget
        return Check(
            TRAVEL,
            None,
            "latched before the episode's first frame (the grasp began in the episode "
            "before): the latch's gap is not in this episode; the net check still applies",
        )
    anchor = float(np.nanmax(gap[max(0, contact - 1) : contact + 1]))
    after, b = gap[contact:], budget[contact:]
    ok = np.isfinite(after) & np.isfinite(b)
    if not ok.any():
        return Check(TRAVEL, None, "no budget recorded after the latch")
    travel = anchor - after
    past = ok & (travel > b + tol)
    most = float(np.nanmax(travel[ok]))
    if past.any():
        i = int(np.flatnonzero(past)[0])
        return Check(
            TRAVEL,
            False,
            f"the jaw closed {most:.3f} mm after the latch, past the budget of {b[i]:.3f} mm "
            f"(+ {tol:.3f} mm allowance) from tick {contact + i}",
        )
    return Check(
        TRAVEL,
        True,
        f"the jaw closed {max(most, 0.0):.3f} mm after the latch, within the budget of "
        f"{float(np.nanmax(b[ok])):.3f} mm plus the {tol:.3f} mm allowance",
    )


def net_check(
    gap: np.ndarray, eps: np.ndarray, robot: RecordedRobot, k_min_d: float | None, tol: float
) -> Check:
    c = robot.control
    if c is None:
        return Check(NET, None, "the controller's settings were not recorded: D unknown")
    if c.diameter_m is None:
        d_mm = c.min_diameter_mm
    elif k_min_d is not None:  # the D the controller used (each cube's own, in simulation)
        d_mm = k_min_d / c.k_min_n_per_m * 1e3
    else:
        d_mm = float(c.diameter_mm)
    net = d_mm * (1.0 - eps) - c.net_tolerance_m * 1e3
    ok = np.isfinite(gap) & np.isfinite(net)
    if not ok.any():
        return Check(NET, None, "no gap recorded")
    below = ok & (gap < net - tol)
    lowest = float(np.nanmin(gap[ok]))
    if below.any():
        i = int(np.flatnonzero(below)[0])
        return Check(
            NET,
            False,
            f"the jaw reached {lowest:.3f} mm, below the net {net[i]:.3f} mm (D = {d_mm:.3g} mm)"
            f" from tick {i}",
        )
    return Check(NET, True, f"the jaw stayed at or above the net (lowest {lowest:.3f} mm)")


def command_check(
    n_closing: int, first_closing: int | None, n_driven: int, first_driven: int | None, law: str
) -> Check:
    if law == "budget":
        return Check(
            COMMAND,
            None,
            "the budget law re-closes under its budget: see travel",
            decisive=False,
        )
    parts = []
    if n_closing:
        parts.append(f"the goal closed with r_hat >= epsilon from tick {first_closing}")
    if n_driven:
        parts.append(
            f"the request passed through to a goal beyond the jaw with r_hat >= epsilon from "
            f"tick {first_driven} (controller off?)"
        )
    if parts:
        return Check(COMMAND, False, "; ".join(parts) + f" ({n_closing + n_driven} ticks)")
    return Check(COMMAND, True, "no closing command with r_hat >= epsilon")


def baseline_check(baseline: float, robot: RecordedRobot) -> Check:
    if not np.isfinite(baseline):
        return Check(BASELINE, None, "no warm-up recorded")
    c = robot.control
    det = c.detector if c is not None else None
    if det is None or det.rest_level is None or det.rest_allowance is None:
        return Check(
            BASELINE, None, "no calibrated rest level (compared across 3 or more grasps instead)"
        )
    # As the controller's guard: a baseline taken while closing sits the offset above rest.
    level = det.rest_level + (det.free_closing_offset if c.close_during_warmup else 0.0)
    off = baseline - level
    text = f"I0 = {baseline:.4g}, calibrated rest level {level:.4g} +- {det.rest_allowance:.4g}"
    return Check(BASELINE, abs(off) <= det.rest_allowance, text)


def baseline_spread_check(baseline: float, median: float, sigma: float, limit: float) -> Check:
    off = (baseline - median) / sigma
    text = (
        f"I0 = {baseline:.4g}, {abs(off):.2g} noise sigmas ({sigma:.3g}) from the dataset's "
        f"median baseline {median:.4g} (limit {limit:g})"
    )
    return Check(BASELINE, abs(off) <= limit, text)


def r_hat_check(
    r_hat: np.ndarray,
    effort: np.ndarray,
    gap: np.ndarray,
    phase: np.ndarray,
    baseline: float,
    close_end: int,
    window: int,
    idle_mm: float,
    was_aborted: bool,
    peak_pct: float,
) -> Check:
    """peak_pct: the grasp's peak r_hat as the table shows it (from the contact latch on)."""
    closed = float(gap[0] - np.nanmin(gap[:close_end])) if close_end > 0 else 0.0
    if not np.isfinite(closed) or closed < idle_mm:
        return Check(R_HAT_ROSE, None, f"the jaw closed {closed:.2f} mm only")
    armed = np.flatnonzero(phase[:close_end] != Phase.WARMUP)
    lo = max(int(armed[0]) if armed.size else close_end, close_end - window)
    w = slice(lo, close_end)
    if close_end - lo < max(2, window // 2) or not np.isfinite(baseline):
        return Check(R_HAT_ROSE, None, "too few armed ticks to tell")
    stuck = bool(np.all(r_hat[w] <= 1e-12))
    below = bool(np.all(effort[w] < baseline))
    frozen = bool(np.ptp(effort[w]) == 0.0)
    if (stuck and below) or frozen:
        why = (
            "the effort repeated one value exactly: a frozen reading, r_hat could not respond"
            if frozen
            else "r_hat stayed at 0 and the effort fell below the baseline: a wrong effort_sign?"
        )
        return Check(
            R_HAT_ROSE,
            False,
            f"over the close's last {close_end - lo} ticks, while the jaw closed "
            f"{closed:.2f} mm, {why}",
            decisive=not was_aborted,
        )
    return Check(R_HAT_ROSE, True, f"r_hat rose to {peak_pct:.3g} %", decisive=not was_aborted)


def closing_commands(
    goal: np.ndarray,
    r_hat: np.ndarray,
    eps: np.ndarray,
    latched: np.ndarray,
    close_dir: float,
    tolerance: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The paper's rule (3.4), tick pairs: (goal moved toward closing while r_hat >= epsilon
    on both ticks after the latch, r_hat >= epsilon per tick)."""
    closing_step = close_dir * np.diff(goal) > tolerance
    over = r_hat >= eps
    return closing_step & over[:-1] & over[1:] & latched[:-1], over


def passed_through(
    goal: np.ndarray,
    request: np.ndarray,
    pos: np.ndarray,
    over: np.ndarray,
    latched: np.ndarray,
    close_dir: float,
    tolerance: float,
    margin: float,
) -> np.ndarray:
    """Ticks whose request went straight to the goal, beyond the jaw, with r_hat >= epsilon:
    a goal that stays put still squeezes toward it (controller off). Frame t + 1 records the
    goal sent for frame t's request."""
    same = np.abs(goal[1:] - request[:-1]) < tolerance
    beyond = close_dir * (request[:-1] - pos[:-1]) > margin
    return same & beyond & over[:-1] & latched[:-1]


def telemetry_or(col: dict, key: str, n: int, fill: float = np.nan) -> np.ndarray:
    v = col.get(key)
    return np.full(n, fill) if v is None else v


def telemetry_count(col: dict, key: str, n: int) -> int:
    """A per-grasp counter's last value (its largest; 0 where the sidecar has no column)."""
    return int(np.nanmax(telemetry_or(col, key, n, 0.0), initial=0))
