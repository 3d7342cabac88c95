"""What a recorded dataset's gripper did, grasp by grasp, from the controller's own telemetry.

Input is the telemetry of a dsgrasp robot (keys in `lerobot_dsgrasp.gripper.telemetry`: in its
sidecar, aligned by `audit/telemetry.py`, or in `observation.state`); output is one
`GraspAudit` per grasp (`audit/segments.py` finds them), with its metrics (paper 4.3), the
checks behind its verdict and the verdict itself (`audit/checks.py`: the ground truth in
simulation; on hardware the jaw travel against the budget, the net, the paper's command rule,
the baseline, r_hat). What the robot was (jaw mapping, controller, settings, the object) comes
from its recording (`audit/recorded.py`), never from the data when it was recorded.
"""

from __future__ import annotations

import math

import numpy as np

from lerobot_dsgrasp.control import Phase
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.sim.metrics import is_damaged

from . import checks as ck
from .checks import BROKEN, HELD, NO_GRASP
from .dataset import DatasetError, EpisodeTrace
from .grasp import AuditSettings, GraspAudit
from .recorded import FROM_MANIFEST, POS, RecordedRobot, recorded_robot, resolve_close_dir
from .segments import closing_ticks, grasp_segments, is_idle, warmup_at_rest

REQUIRED_KEYS = (
    tm.EFFORT,
    tm.GAP_MM,
    tm.STRAIN_HAT,
    tm.FORCE_HAT,
    tm.EPSILON,
    tm.CONTACT,
    tm.PHASE,
    tm.GRIPPER_GOAL,
)


def missing_keys(trace: EpisodeTrace, keys=REQUIRED_KEYS) -> list[str]:
    return [k for k in keys if k not in trace.state]


def require_telemetry(state_names: list[str], root: object = "") -> None:
    """Refuse a dataset without the controller telemetry, saying what to do instead."""
    missing = [k for k in REQUIRED_KEYS if k not in state_names]
    if not missing:
        return
    hint = (
        "the telemetry of a dsgrasp robot's recording is in its telemetry sidecar "
        "(lerobot_dsgrasp.audit.telemetry.attach_telemetry aligns it); a plain so101_follower "
        "recording has none: use the replay audit (dsgrasp-audit --replay.enabled=true) to "
        "replay its gripper commands onto so101_dsgrasp_sim"
        if tm.EFFORT in missing
        else "record with --robot.type=so101_dsgrasp or so101_dsgrasp_sim"
    )
    raise DatasetError(
        f"{root}: observation.state lacks {', '.join(missing)}; {hint}. "
        f"Found: {', '.join(state_names)}"
    )


def close_direction(trace: EpisodeTrace, robot_type: str | None = None) -> float:
    """-1 when closing lowers gripper.pos (stock SO-101), +1 when it raises it: the robot's
    recorded jaw mapping; without one, audit/recorded.py's fallback (and its note)."""
    return resolve_close_dir(trace, robot_type)[0]


def _median(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else float("nan")


def _law(robot: RecordedRobot, col: dict) -> tuple[str, str | None]:
    if robot.law != "unknown":
        return robot.law, None
    budget = col.get(tm.BUDGET_MM)
    if budget is not None and np.nanmax(budget, initial=0.0) > 0:
        return "budget", "controller not recorded: the budget law (a strain budget was granted)"
    return "unknown", "controller not recorded: checked by the paper's command rule"


def audit_grasp(
    trace: EpisodeTrace,
    grasp: int,
    segment: tuple[int, int, int],
    settings: AuditSettings | None = None,
    close_dir: float | None = None,
    robot: RecordedRobot | None = None,
    close_dir_source: str = FROM_MANIFEST,
) -> GraspAudit:
    st = settings or AuditSettings()
    robot = robot if robot is not None else recorded_robot(trace)
    start, end, span = segment
    col = {k: v[start:end] for k, v in trace.state.items()}
    n = end - start
    phase = np.rint(np.nan_to_num(col[tm.PHASE])).astype(int)
    r_hat, f_hat, eps = col[tm.STRAIN_HAT], col[tm.FORCE_HAT], col[tm.EPSILON]
    effort, goal, gap = col[tm.EFFORT], col[tm.GRIPPER_GOAL], col[tm.GAP_MM]
    notes: list[str] = []

    latched = col[tm.CONTACT] > 0.5
    contact = np.flatnonzero(latched)
    contact_tick = int(contact[0]) if contact.size else None
    hold = np.flatnonzero(phase == Phase.HOLD)
    commit_tick = int(hold[0]) if hold.size else None
    if close_dir is None:
        close_dir, close_dir_source = resolve_close_dir(trace, robot.robot_type)
    cd = close_dir
    fault = col.get(tm.FAULT, np.zeros(n)) > 0.5
    at_rest = warmup_at_rest(phase, goal, cd, st.goal_tolerance)
    counted = closing_ticks(phase, fault, at_rest is True)
    # The controller checks its timeout on each closing tick before the commit tick.
    last = (commit_tick if commit_tick is not None else n) - 1
    timeout = last >= 0 and int(counted[last]) >= st.timeout_ticks
    released = commit_tick is None and not timeout

    eps_now = float(_median(eps))
    if eps.size and np.nanmax(eps) - np.nanmin(eps) > 1e-6:
        notes.append(
            f"epsilon changed during the grasp ({np.nanmin(eps) * 100:.3g}-"
            f"{np.nanmax(eps) * 100:.3g} %); checked tick by tick"
        )
    if commit_tick is not None:
        # The hold is the hold_ticks ticks after the commit tick (paper 4.3).
        hi = min(commit_tick + 1 + st.hold_ticks, n)
        lo = max(commit_tick + 1, hi - st.settle_ticks)
        settled_from = "hold"
        if hi - commit_tick - 1 < st.hold_ticks:
            notes.append(f"hold shorter than {st.hold_ticks} ticks ({hi - commit_tick - 1})")
    else:
        hi, lo = n, max(0, n - st.settle_ticks)
        settled_from = "end"

    warm = np.flatnonzero(phase == Phase.WARMUP)
    warm = warm[warm < (contact_tick if contact_tick is not None else n)]
    # The controller's own I0 where the robot recorded it (its estimator may be the median);
    # else the mean over the warm-up frames, the paper's.
    recorded = col.get(tm.BASELINE)
    armed = np.flatnonzero(phase != Phase.WARMUP) if recorded is not None else []
    if len(armed) and recorded[armed[0]] != 0.0:
        baseline = float(recorded[armed[0]])
    elif warm.size:
        baseline = float(np.mean(effort[warm]))
    else:
        baseline = float("nan")
        notes.append("no warm-up frames recorded: baseline unknown")

    # the paper's command rule, and a request passed through beyond the jaw (controller off)
    bad, over = ck.closing_commands(goal, r_hat, eps, latched, cd, st.goal_tolerance)
    n_bad = int(np.count_nonzero(bad))
    first_bad = int(np.flatnonzero(bad)[0]) if n_bad else None
    n_driven, first_driven = 0, None
    request = trace.action.get(POS)
    if request is not None and POS in col and n > 1:
        driven = ck.passed_through(
            goal, request[start:end], col[POS], over, latched, cd, st.goal_tolerance,
            st.pass_through_margin,
        )  # fmt: skip
        driven &= ~bad
        n_driven = int(np.count_nonzero(driven))
        first_driven = int(np.flatnonzero(driven)[0]) if n_driven else None

    # r_hat = F_hat / (k_min D) on every tick: the product the estimate used (each cube's own D
    # in simulation), from the squeeze, or from the noise of a close that never latched
    k_min_d = None
    lo_kd = contact_tick if contact_tick is not None else 0
    ok = (f_hat[lo_kd:] > 0) & (r_hat[lo_kd:] > 0)
    if ok.any():
        k_min_d = float(np.median(f_hat[lo_kd:][ok] / r_hat[lo_kd:][ok]))

    # An abort ends the grasp: its code shows in the first frame after it (the telemetry is
    # taken before the tick's command), so that frame counts too.
    after_end = min(end + 1, len(trace))
    codes = ck.fault_codes(
        trace.state[tm.FAULT_CODE][start:after_end] if tm.FAULT_CODE in trace.state else np.zeros(0)
    )
    was_aborted = ck.aborted(codes, phase)
    for c in codes:
        name = getattr(c, "name", str(c))
        reason = getattr(c, "reason", "an unknown code")
        notes.append(f"fault {int(c)} {name}: {reason}")
    law, law_note = _law(robot, col)
    if law_note:
        notes.append(law_note)

    has_truth = tm.TRUE_STRAIN in trace.state
    checks: list[ck.Check] = []
    if has_truth:
        checks.append(
            ck.true_strain_check(trace.state[tm.TRUE_STRAIN][start:end], eps, st.damage_ticks)
        )
    tol = ck.tolerance_mm(robot, st.travel_tolerance_mm)
    if law == "budget":
        budget, carried = ck.telemetry_or(col, tm.BUDGET_MM, n), start == 0 and contact_tick == 0
        checks.append(ck.travel_check(gap, budget, contact_tick, tol, carried))
        checks.append(ck.net_check(gap, eps, robot, k_min_d, tol))
    checks.append(ck.command_check(n_bad, first_bad, n_driven, first_driven, law))
    checks.append(ck.baseline_check(baseline, robot))
    close_end = commit_tick if commit_tick is not None else n
    abort_at = np.flatnonzero(phase == Phase.ABORTED)
    if abort_at.size:
        close_end = min(close_end, int(abort_at[0]))
    # one peak for the table and the r_hat check: from the latch on, else over the close
    seen = r_hat[contact_tick:] if contact_tick is not None else r_hat[:close_end]
    peak = float(np.nanmax(seen)) * 100 if np.isfinite(seen).any() else math.nan
    checks.append(
        ck.r_hat_check(
            r_hat,
            effort,
            gap,
            phase,
            baseline,
            close_end,
            st.settle_ticks,
            st.idle_closing_mm,
            was_aborted,
            peak,
        )  # fmt: skip
    )
    window, margin = _relief_margin(robot, k_min_d)
    checks.append(ck.external_load_check(r_hat, eps, phase, margin, window, st.external_load_ticks))
    audit = GraspAudit(
        episode=trace.episode_index,
        grasp=grasp,
        start_frame=start,
        n_ticks=n,
        epsilon_pct=eps_now * 100,
        contact_tick=contact_tick,
        commit_tick=commit_tick,
        timeout=bool(timeout),
        released_before_commit=bool(released),
        peak_r_hat_pct=peak,
        settled_r_hat_pct=_median(r_hat[lo:hi]) * 100,
        settled_from=settled_from,
        grip_force_n=_median(f_hat[lo:hi]),
        grip_effort=_median(effort[lo:hi]) - baseline,
        baseline_effort=baseline,
        closed_past_epsilon_ticks=n_bad + n_driven,
        n_faults=int(np.count_nonzero(fault)),
        faults=[getattr(c, "name", str(c)) for c in codes],
        aborted=was_aborted,
        law=law,
        close_dir=float(cd),
        close_dir_source=close_dir_source,
        noise_sigma=robot.control.detector.noise_sigma if robot.control is not None else None,
        k_min_d=k_min_d,
        relief_events=ck.telemetry_count(col, tm.RELIEF_EVENTS, n),
        arm_hold_events=ck.telemetry_count(col, tm.ARM_HOLD_EVENTS, n),
        notes=notes,
    )
    outside = robot.outside_guarantee()
    if outside:
        notes.append(outside)
    if has_truth:
        true = trace.state[tm.TRUE_STRAIN][start:span]
        audit.true_peak_pct = float(np.nanmax(true)) * 100 if true.size else math.nan
        audit.true_settled_pct = _median(true[lo:hi]) * 100
        truth = next(c for c in checks if c.name == ck.TRUE_STRAIN)
        audit.true_above_epsilon = None if truth.passed is None else not truth.passed
        if true.size:
            audit.damage = is_damaged(true, st.damage_strain_pct / 100, st.damage_ticks)
            in_grasp = trace.state[tm.TRUE_STRAIN][start:end]
            if audit.damage and not (
                in_grasp.size and is_damaged(in_grasp, st.damage_strain_pct / 100, st.damage_ticks)
            ):
                notes.append("damage after the release (the open jaw or the arm loaded the object)")
    set_checks(audit, checks, has_truth and not st.hardware_rule)
    return audit


def _relief_margin(robot: RecordedRobot, k_min_d: float | None) -> tuple[int, float | None]:
    """(window, margin as a strain) of the recorded controller's hold relief: the noise
    margin a windowed r_hat must clear epsilon by (control/relief.py); None: not recorded."""
    c = robot.control
    if c is None or k_min_d is None or c.hold_law != "budget":
        return (c.relief_window_ticks if c is not None else 3), None
    relief = _reliefs.get(repr(c))
    if relief is None:
        relief = _reliefs[repr(c)] = c.relief(c.certificate())
    return c.relief_window_ticks, relief.margin(c.k_min_n_per_m, k_min_d / c.k_min_n_per_m)


_reliefs: dict = {}  # per recorded configuration (its certificate takes ~0.15 s)


def set_checks(audit: GraspAudit, checks: list[ck.Check], has_truth: bool) -> None:
    """Record the checks and the verdict they give (the one rule: checks.decide)."""
    audit.checks = [c.as_dict() for c in checks]
    audit.verdict, audit.reasons = ck.decide(checks, has_truth)
    for c in checks:
        if c.passed is False and f"{c.name}: {c.detail}" not in audit.reasons:
            why = "the ground truth decides in simulation" if has_truth else "not decisive here"
            if not has_truth and c.name == ck.TRUE_STRAIN:
                why = "settings.hardware_rule: the hardware checks decide"
            note = f"{c.name} check failed ({why}): {c.detail}"
            if note not in audit.notes:
                audit.notes.append(note)


def audit_episode(
    trace: EpisodeTrace,
    settings: AuditSettings | None = None,
    robot_type: str | None = None,
    close_dir: float | None = None,
) -> list[GraspAudit]:
    """Every grasp of one episode; an episode without any is one `no grasp` row (grasp -1).

    close_dir: the jaw mapping to use where the recording has none (--close_dir)."""
    missing = missing_keys(trace)
    if missing:
        raise DatasetError(f"episode {trace.episode_index} lacks {', '.join(missing)}")
    st = settings or AuditSettings()
    robot = recorded_robot(trace, robot_type)
    cd, source = resolve_close_dir(trace, robot.robot_type, close_dir)
    segments = [s for s in grasp_segments(trace) if not is_idle(trace, s, st.idle_closing_mm)]
    if not segments:
        return [_no_grasp(trace, cd, source)]
    return [audit_grasp(trace, i, s, st, cd, robot, source) for i, s in enumerate(segments)]


def audit_dataset(
    traces: list[EpisodeTrace],
    settings: AuditSettings | None = None,
    robot_type: str | None = None,
    close_dir: float | None = None,
) -> dict[int, list[GraspAudit]]:
    """Every episode's grasps; baselines without a calibrated rest level are then compared
    across the dataset's grasps (checks.baseline_spread_check)."""
    st = settings or AuditSettings()
    by_episode = {t.episode_index: audit_episode(t, st, robot_type, close_dir) for t in traces}
    has_truth = {
        t.episode_index: tm.TRUE_STRAIN in t.state and not st.hardware_rule for t in traces
    }
    grasps = [a for v in by_episode.values() for a in v if a.grasp >= 0]
    levels = np.array([a.baseline_effort for a in grasps], dtype=float)
    levels = levels[np.isfinite(levels)]
    if levels.size >= 3:
        median = float(np.median(levels))
        for a in grasps:
            checks = [ck.Check(**c) for c in a.checks]
            i = next((j for j, c in enumerate(checks) if c.name == ck.BASELINE), None)
            if i is None or checks[i].passed is not None or not a.noise_sigma:
                continue
            if not np.isfinite(a.baseline_effort):
                continue
            checks[i] = ck.baseline_spread_check(
                a.baseline_effort, median, a.noise_sigma, st.baseline_outlier_sigma
            )
            set_checks(a, checks, has_truth[a.episode])
    return by_episode


def _no_grasp(trace: EpisodeTrace, close_dir: float, source: str) -> GraspAudit:
    nan = math.nan
    eps = trace.state[tm.EPSILON]
    return GraspAudit(
        episode=trace.episode_index,
        grasp=-1,
        start_frame=0,
        n_ticks=0,
        epsilon_pct=_median(eps) * 100,
        contact_tick=None,
        commit_tick=None,
        timeout=False,
        released_before_commit=False,
        peak_r_hat_pct=nan,
        settled_r_hat_pct=nan,
        settled_from="none",
        grip_force_n=nan,
        grip_effort=nan,
        baseline_effort=nan,
        closed_past_epsilon_ticks=0,
        n_faults=0,
        verdict=NO_GRASP,
        close_dir=float(close_dir),
        close_dir_source=source,
        notes=["no grasp in this episode (the gate never closed the jaw)"],
    )


__all__ = [
    "BROKEN",
    "HELD",
    "NO_GRASP",
    "POS",
    "REQUIRED_KEYS",
    "AuditSettings",
    "GraspAudit",
    "audit_dataset",
    "audit_episode",
    "audit_grasp",
    "close_direction",
    "closing_ticks",
    "grasp_segments",
    "missing_keys",
    "require_telemetry",
    "warmup_at_rest",
]
