"""What a grasp controller reports each tick."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from .faults import FaultCode


class Phase(IntEnum):
    """Where the close is; the integer codes are what telemetry records."""

    WARMUP = 0  # collecting the N_warm samples of the baseline I0; detection disarmed
    APPROACH = 1  # armed, effort below threshold: closing at v_close
    CONFIRMING = 2  # above threshold, persistence window not yet full
    SQUEEZE = 3  # contact latched, control law acting, not yet committed
    HOLD = 4  # committed; the law stays active (re-closes if r_hat drops during a lift)
    ABORTED = 5  # a fault before the latch ended the close (budget law); the jaw reopened
    PUSH = 6  # a latch wider than any declared object: pushing it on while the bound allows


@dataclass
class GraspState:
    """Readable controller state, updated in place each tick (no allocation in the loop)."""

    tick: int = -1
    phase: Phase = Phase.WARMUP
    gap_m: float = float("nan")
    effort: float = float("nan")
    i0: float | None = None
    f_hat: float = 0.0
    r_hat: float = 0.0
    epsilon: float = float("nan")
    diameter_m: float | None = None
    k_used: float = float("nan")
    noise_margin: float = 0.0  # strain held below epsilon for effort noise (fraction)
    latched: bool = False
    x_c: float | None = None
    i_c: float | None = None
    f_hat_c: float | None = None
    latch_tick: int | None = None
    committed: bool = False
    commit_tick: int | None = None
    closing_ticks: int = 0
    timed_out: bool = False
    fault: str | None = None  # this tick's rejected-sample description, if any
    n_faults: int = 0
    consecutive_faults: int = 0
    command: float = 0.0
    # -- the budget law's guard (None / NONE under the paper's law and the baselines) --
    fault_code: FaultCode = FaultCode.NONE  # why the close aborted or holds; see faults.py
    fault_detail: str | None = None  # the numbers behind it, in words
    aborted: bool = False
    start_gap_m: float | None = None  # the jaw at the close's first valid sample
    goal_gap_m: float | None = None  # where the commanded goal is, integrated from the commands
    limit_gap_m: float | None = None  # the goal never closes below this gap
    ucb: float | None = None  # upper confidence bound of the true strain at the latch
    budget_m: float | None = None  # closing travel granted at the latch (gap units)
    push_tick: int | None = None  # the tick a latch wider than any object started a push
    r_hat_mean: float | None = None  # mean r_hat over the hold window (budget law, held)
    relief_m: float = 0.0  # how far hold relief holds the goal open beyond the hold's goal
    relief_events: int = 0  # relief acts this grasp (control/relief.py)
    outside_load: bool = False  # relief reads a load from outside the jaw (HoldRelief.loaded)
