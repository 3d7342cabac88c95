"""What a grasp controller reports each tick."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum


class Phase(IntEnum):
    """Where the close is; the integer codes are what telemetry records."""

    WARMUP = 0  # collecting the N_warm samples of the baseline I0; detection disarmed
    APPROACH = 1  # armed, effort below threshold: closing at v_close
    CONFIRMING = 2  # above threshold, persistence window not yet full
    SQUEEZE = 3  # contact latched, control law acting, not yet committed
    HOLD = 4  # committed; the law stays active (re-closes if r_hat drops during a lift)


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
    fault: str | None = None
    n_faults: int = 0
    consecutive_faults: int = 0
    command: float = 0.0
