"""Where an episode's grasps are, and how the controller counted their ticks.

A grasp is a run of frames with `dsgrasp.active = 1` (the gate owns the gripper) and the frame
before it, whose close request started the controller: tick 0 of a grasp is the controller's
tick 0.
"""

from __future__ import annotations

import numpy as np

from lerobot_dsgrasp.control import Phase
from lerobot_dsgrasp.gripper import telemetry as tm

from .dataset import EpisodeTrace


def grasp_segments(trace: EpisodeTrace) -> list[tuple[int, int, int]]:
    """(start, end, span) per grasp: its ticks are frames [start, end), and [start, span)
    reaches up to the next grasp, for ground truth after the release. An episode without any
    active frame has none (an empty list, never an error).

    A grasp starts one frame before its first active one: the close request of that frame
    started the controller on the sample observed in it (controller tick 0), and the next
    frame is the first to show the state (tick 1).
    """
    n = len(trace)
    if n == 0:
        return []
    if tm.ACTIVE not in trace.state:
        return [(0, n, n)]
    active = trace.state[tm.ACTIVE] > 0.5
    first = np.flatnonzero(active & ~np.concatenate([[False], active[:-1]]))
    ends = np.flatnonzero(active & ~np.concatenate([active[1:], [False]])) + 1
    if not len(first):
        return []
    starts = np.maximum(first - 1, 0)
    spans = [*starts[1:], n]
    return [(int(s), int(e), int(sp)) for s, e, sp in zip(starts, ends, spans, strict=True)]


def is_idle(trace: EpisodeTrace, segment: tuple[int, int, int], idle_closing_mm: float) -> bool:
    """A "grasp" without contact in which the jaw closed less than idle_closing_mm: the gate
    also engages when a jaw resting a hair more open than its goal reads as a close request."""
    start, end, _ = segment
    if np.any(trace.state[tm.CONTACT][start:end] > 0.5):
        return False
    gap = trace.state[tm.GAP_MM][start:end]
    return gap.size == 0 or float(gap[0] - np.nanmin(gap)) < idle_closing_mm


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
