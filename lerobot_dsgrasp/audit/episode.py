"""What a recorded dataset's gripper did, grasp by grasp, from the controller's own telemetry.

Input is the telemetry the dsgrasp robots record into `observation.state` (keys in
`lerobot_dsgrasp.gripper.telemetry`); output is one `GraspAudit` per grasp. A grasp is a run
of frames with `dsgrasp.active = 1` (the gate owns the gripper) and the frame before it,
whose close request started the controller: tick 0 of a grasp is the controller's tick 0.

The bound check follows paper 3.4: the controller must never *command* compression past
epsilon. A frame breaks it when r_hat is at or above epsilon on that frame and the next one
and the gripper goal still moved toward closing between them (two frames, so the check does
not depend on whether a robot records this tick's goal or the previous one; a single-tick
overshoot that the law clips is not a violation). A stiff object held at the latch with
r_hat above epsilon is *not* a violation ("detection-dominated", paper 6.3): nothing closed
further. A goal that stays put but was passed through from a request well beyond the jaw
(controller off) while r_hat was at or above epsilon breaks it too: the servo keeps
squeezing toward it. Where the simulation's ground truth was recorded, the true strain is
also checked against epsilon and against the paper's damage rule (4.3), both with the same
persistence (strain above the line for >= 5 consecutive ticks).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from lerobot_dsgrasp.control import Phase
from lerobot_dsgrasp.control.validation import require_int_at_least, require_positive
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.sim.metrics import is_damaged, longest_run_above

from .dataset import DatasetError, EpisodeTrace

POS = "gripper.pos"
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


@dataclass
class AuditSettings:
    """How the metrics are read off a grasp (paper 4.3 defaults)."""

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

    def __post_init__(self) -> None:
        require_int_at_least("settle_ticks", self.settle_ticks, 1)
        require_int_at_least("hold_ticks", self.hold_ticks, self.settle_ticks)
        require_int_at_least("timeout_ticks", self.timeout_ticks, 1)
        require_positive("damage_strain_pct", self.damage_strain_pct, "%")
        require_int_at_least("damage_ticks", self.damage_ticks, 1)
        require_positive("goal_tolerance", self.goal_tolerance, "gripper units")
        require_positive("idle_closing_mm", self.idle_closing_mm, "mm")
        require_positive("pass_through_margin", self.pass_through_margin, "gripper units")


@dataclass
class GraspAudit:
    """One grasp. Strains in percent; ticks from the grasp's first active frame; None = never."""

    episode: int
    grasp: int  # index of the grasp within its episode
    start_frame: int
    n_ticks: int  # active frames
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
    baseline_effort: float  # I0: mean effort over the warm-up frames
    closed_past_epsilon_ticks: int
    bound_held: bool
    n_faults: int
    k_min_d: float | None = None  # F_hat / r_hat: the k_min * D the estimate used, N
    true_peak_pct: float | None = None
    true_settled_pct: float | None = None
    true_above_epsilon: bool | None = None  # true strain > epsilon for >= damage_ticks ticks
    damage: bool | None = None  # true strain > damage line for >= damage_ticks ticks
    notes: list[str] = field(default_factory=list)

    @property
    def violation(self) -> bool:
        return (not self.bound_held) or bool(self.true_above_epsilon)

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


def close_direction(trace: EpisodeTrace) -> float:
    """-1 when closing lowers gripper.pos (stock SO-101), +1 when it raises it.

    The robot's jaw mapping when the sidecar gave it; else read off the data: the jaw gap
    shrinks while closing, so the sign of d(pos) * d(gap) tells which way is closed.
    """
    if trace.close_dir is not None:
        return trace.close_dir
    if not trace.has(POS, tm.GAP_MM):
        return -1.0
    dp = np.diff(trace.state[POS])
    dg = np.diff(trace.state[tm.GAP_MM])
    s = float(np.nansum(dp * dg))
    return -1.0 if s >= 0 else 1.0


def grasp_segments(trace: EpisodeTrace) -> list[tuple[int, int, int]]:
    """(start, end, span) per grasp: its ticks are frames [start, end), and [start, span)
    reaches up to the next grasp, for ground truth after the release.

    A grasp starts one frame before its first active one: the close request of that frame
    started the controller on the sample observed in it (controller tick 0), and the next
    frame is the first to show the state (tick 1).
    """
    n = len(trace)
    if tm.ACTIVE not in trace.state:
        return [(0, n, n)] if n else []
    active = trace.state[tm.ACTIVE] > 0.5
    first = np.flatnonzero(active & ~np.concatenate([[False], active[:-1]]))
    ends = np.flatnonzero(active & ~np.concatenate([active[1:], [False]])) + 1
    starts = np.maximum(first - 1, 0)
    spans = list(starts[1:]) + [n] if len(starts) else []  # no active frame: no grasp
    return [(int(s), int(e), int(sp)) for s, e, sp in zip(starts, ends, spans, strict=True)]


def _median(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.median(x)) if x.size else float("nan")


def warmup_at_rest(
    phase: np.ndarray, goal: np.ndarray, close_dir: float, tolerance: float
) -> bool | None:
    """Whether the controller took its baseline at rest (close_during_warmup=false, the
    hardware setting) rather than while closing, read off the grasp's recorded goals: at rest
    the goal does not move during the warm-up. None: too few warm-up frames to tell.

    Frame 0 shows the goal from before the grasp, and a robot may record either this tick's
    goal or the previous one, so frames 1 to the last warm-up frame show warm-up goals in
    both cases.
    """
    warm = np.flatnonzero(phase == Phase.WARMUP)
    if warm.size == 0 or warm[-1] < 2:
        return None
    g = goal[1 : warm[-1] + 1]
    g = g[np.isfinite(g)]
    if g.size < 2:
        return None
    return not close_dir * (g[-1] - g[0]) > tolerance


def closing_ticks(phase: np.ndarray, fault: np.ndarray, warmup_at_rest: bool) -> np.ndarray:
    """Per tick, the controller's count of closing ticks so far (GraspController.step): a
    rejected sample is not one, nor, when the baseline is taken at rest, a warm-up tick."""
    counts = ~fault
    if warmup_at_rest:
        counts &= phase != Phase.WARMUP
    return np.cumsum(counts)


def audit_grasp(
    trace: EpisodeTrace,
    grasp: int,
    segment: tuple[int, int, int],
    settings: AuditSettings | None = None,
    close_dir: float | None = None,
) -> GraspAudit:
    st = settings or AuditSettings()
    start, end, span = segment
    col = {k: v[start:end] for k, v in trace.state.items()}
    n = end - start
    phase = np.rint(col[tm.PHASE]).astype(int)
    r_hat, f_hat, eps = col[tm.STRAIN_HAT], col[tm.FORCE_HAT], col[tm.EPSILON]
    effort, goal = col[tm.EFFORT], col[tm.GRIPPER_GOAL]
    notes: list[str] = []

    contact = np.flatnonzero(col[tm.CONTACT] > 0.5)
    contact_tick = int(contact[0]) if contact.size else None
    hold = np.flatnonzero(phase == Phase.HOLD)
    commit_tick = int(hold[0]) if hold.size else None
    cd = close_direction(trace) if close_dir is None else close_dir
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

    after = slice(contact_tick, None) if contact_tick is not None else slice(0, 0)
    peak = float(np.nanmax(r_hat[after])) * 100 if contact_tick is not None else float("nan")

    closing_step = cd * np.diff(goal) > st.goal_tolerance
    over = r_hat >= eps
    latched = col[tm.CONTACT] > 0.5
    bad = closing_step & over[:-1] & over[1:] & latched[:-1]
    n_bad = int(np.count_nonzero(bad))
    if n_bad:
        first = int(np.flatnonzero(bad)[0])
        notes.append(f"goal closed with r_hat >= epsilon from tick {first}")
    # A goal that stays put can still command compression: the request passed through
    # (controller off) to a goal well beyond the jaw. The recorded goal of frame t + 1 is the
    # one sent for frame t's request.
    request = trace.action.get(POS)
    if request is not None and POS in col and n > 1:
        req = request[start:end]
        passed = np.abs(goal[1:] - req[:-1]) < st.goal_tolerance
        beyond = cd * (req[:-1] - col[POS][:-1]) > st.pass_through_margin
        driven = passed & beyond & over[:-1] & latched[:-1]
        n_driven = int(np.count_nonzero(driven & ~bad))
        if n_driven:
            first = int(np.flatnonzero(driven)[0])
            notes.append(
                f"request passed through to a goal beyond the jaw with r_hat >= "
                f"epsilon from tick {first} (controller off?)"
            )
            n_bad += n_driven

    k_min_d = None
    if contact_tick is not None:
        ok = (f_hat[contact_tick:] > 0) & (r_hat[contact_tick:] > 0)
        if ok.any():
            k_min_d = float(np.median(f_hat[contact_tick:][ok] / r_hat[contact_tick:][ok]))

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
        closed_past_epsilon_ticks=n_bad,
        bound_held=n_bad == 0,
        n_faults=int(np.count_nonzero(fault)),
        k_min_d=k_min_d,
        notes=notes,
    )
    if tm.TRUE_STRAIN in trace.state:
        true = trace.state[tm.TRUE_STRAIN][start:span]
        audit.true_peak_pct = float(np.nanmax(true)) * 100 if true.size else float("nan")
        audit.true_settled_pct = _median(true[lo:hi]) * 100
        eps_span = np.concatenate([eps, np.full(span - end, eps[-1] if n else np.nan)])
        if true.size:
            audit.true_above_epsilon = longest_run_above(true - eps_span, 0.0) >= st.damage_ticks
            audit.damage = is_damaged(true, st.damage_strain_pct / 100, st.damage_ticks)
    return audit


def audit_episode(trace: EpisodeTrace, settings: AuditSettings | None = None) -> list[GraspAudit]:
    """Every grasp of one episode; an episode without any is reported as grasp -1."""
    missing = missing_keys(trace)
    if missing:
        raise DatasetError(f"episode {trace.episode_index} lacks {', '.join(missing)}")
    st = settings or AuditSettings()
    cd = close_direction(trace)
    segments = [seg for seg in grasp_segments(trace) if not _idle(trace, seg, st)]
    if not segments:
        return [_no_grasp(trace)]
    return [audit_grasp(trace, i, seg, st, cd) for i, seg in enumerate(segments)]


def _idle(trace: EpisodeTrace, segment: tuple[int, int, int], st: AuditSettings) -> bool:
    start, end, _ = segment
    if np.any(trace.state[tm.CONTACT][start:end] > 0.5):
        return False
    gap = trace.state[tm.GAP_MM][start:end]
    return gap.size == 0 or float(gap[0] - np.min(gap)) < st.idle_closing_mm


def _no_grasp(trace: EpisodeTrace) -> GraspAudit:
    nan = float("nan")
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
        bound_held=True,
        n_faults=0,
        notes=["no grasp in this episode (the gate never closed the jaw)"],
    )
