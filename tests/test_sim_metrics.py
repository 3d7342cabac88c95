"""Trial metrics on hand-made traces (paper section 4.3)."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_dsgrasp.sim.metrics import (
    SuccessCriteria,
    carried_strain,
    is_damaged,
    lift_outcome,
    longest_run_above,
    strain_at_stop,
)


def test_strain_at_stop_is_median_of_last_ten_hold_ticks() -> None:
    hold = np.concatenate([np.full(10, 0.05), np.full(10, 0.006)])  # early ticks ignored
    hold[14] = 0.2  # a one-tick solver transient
    assert strain_at_stop(hold) == pytest.approx(0.006)
    ramp = np.arange(20) / 1000.0
    assert strain_at_stop(ramp) == pytest.approx(np.median(ramp[10:]))


def test_strain_at_stop_needs_ten_ticks() -> None:
    with pytest.raises(ValueError, match="hold_strain"):
        strain_at_stop(np.zeros(9))


def test_carried_strain_is_median_over_top_hold() -> None:
    top = np.array([0.004, 0.005, 0.9, 0.006, 0.005])
    assert carried_strain(top) == pytest.approx(0.005)


@pytest.mark.parametrize(
    ("run", "damaged"),
    [(4, False), (5, True), (12, True)],
)
def test_damage_needs_five_consecutive_ticks_above_threshold(run: int, damaged: bool) -> None:
    trace = np.full(50, 0.01)
    trace[20 : 20 + run] = 0.016
    assert is_damaged(trace) is damaged


def test_damage_counts_consecutive_not_total_ticks() -> None:
    trace = np.full(40, 0.01)
    trace[[3, 4, 5, 6, 10, 11, 12, 13, 30]] = 0.02  # 9 ticks above, longest run 4
    assert longest_run_above(trace, 0.015) == 4
    assert not is_damaged(trace)


def test_damage_threshold_is_strict() -> None:
    assert not is_damaged(np.full(10, 0.015))
    assert is_damaged(np.full(10, 0.0151))
    assert not is_damaged(np.full(10, 0.02), threshold=0.025)


def test_damage_rejects_bad_parameters() -> None:
    with pytest.raises(ValueError, match="min_ticks"):
        is_damaged(np.zeros(5), min_ticks=0)
    with pytest.raises(ValueError, match="threshold"):
        is_damaged(np.zeros(5), threshold=float("nan"))


def _lift(cube_drop: float = 0.0, speed: float = 0.0):
    gripper = np.array([[0.24, 0.018, 0.045], [0.24, 0.018, 0.105]])
    cube = gripper.copy()
    cube[1, 2] -= cube_drop
    return cube, gripper, np.full(50, speed)


def test_held_cube_is_a_success() -> None:
    out = lift_outcome(*_lift())
    assert out.success
    assert out.cube_rise_m == pytest.approx(0.06)
    assert out.slip_m == pytest.approx(0.0)


def test_slipped_or_dropped_or_moving_cube_fails() -> None:
    assert not lift_outcome(*_lift(cube_drop=0.006)).success  # slipped beyond 5 mm
    assert lift_outcome(*_lift(cube_drop=0.004)).success  # within tolerance
    assert not lift_outcome(*_lift(cube_drop=0.06)).success  # left on the table
    assert not lift_outcome(*_lift(speed=0.05)).success  # still sliding at the top
    loose = SuccessCriteria(slip_tolerance_m=0.05)
    out = lift_outcome(*_lift(cube_drop=0.035), criteria=loose)
    assert not out.success  # rose 25 mm of the gripper's 60: less than half


def test_settling_looks_only_at_the_last_ticks() -> None:
    cube, gripper, speed = _lift()
    speed[:40] = 0.1  # swinging early in the hold, settled at the end
    assert lift_outcome(cube, gripper, speed).success


def test_lift_outcome_rejects_bad_shapes() -> None:
    cube, gripper, speed = _lift()
    with pytest.raises(ValueError, match="cube_pos"):
        lift_outcome(cube[0], gripper, speed)
    with pytest.raises(ValueError, match="gripper"):
        lift_outcome(cube, gripper[::-1], speed)
