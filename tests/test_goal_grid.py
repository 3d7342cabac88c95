"""LeRobot writes Goal_Position through int(): the gate rounds every goal toward open on the
bus's raw grid first, so the truncation can never close the jaw further than asked."""

import numpy as np
import pytest

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.gripper.gate import GripperGate


@pytest.mark.parametrize(
    ("close_dir", "a", "b"),
    [
        (-1.0, 20.48, 1000.0),
        (-1.0, -20.48, 3048.0),
        (1.0, 20.48, 1000.0),
        (1.0, -12.5, 1300.0),
        (-1.0, 1.0, -50.0),
    ],
    ids=["closing-lowers", "drive-mode", "closing-raises", "raises-drive-mode", "negative-raw"],
)
def test_truncated_goal_is_never_more_closed_than_asked(close_dir, a, b):
    gate = GripperGate(ControllerConfig(), close_dir=close_dir, units_per_m=1e3, goal_grid=(a, b))
    for u in np.random.default_rng(0).uniform(0.0, 100.0, 5000):
        written = gate._send(float(u))
        raw = int(a * written + b)  # what the bus does with it (LeRobot's _unnormalize)
        assert close_dir * (raw - b) / a <= close_dir * u + 1e-9
        assert abs((raw - b) / a - u) <= 1.0 / abs(a) + 1e-9  # and at most one tick away


def test_the_simulated_feetech_bus_truncates_and_the_gate_keeps_ahead_of_it():
    from lerobot_dsgrasp.robots import SO101DsgraspSim, SO101DsgraspSimConfig

    robot = SO101DsgraspSim(
        SO101DsgraspSimConfig(
            effort_preset="feetech", control=ControllerConfig(epsilon_pct=2.0), seed=1
        )
    )
    robot.connect()
    ticks = robot._ticks_per_unit
    assert ticks == pytest.approx(robot._q_span / 100 * 4096 / (2 * np.pi))
    arm = {k: v for k, v in robot.get_observation().items() if k.endswith(".pos")}
    asked = []
    for _ in range(150):
        robot.get_observation()
        sent = robot.send_action({**arm, "gripper.pos": 0.0})
        asked.append(robot.gate._last_sent)
        on_grid = sent["gripper.pos"] * ticks
        assert on_grid == pytest.approx(round(on_grid), abs=1e-4)  # a whole raw tick
        assert sent["gripper.pos"] >= robot.gate._last_sent - 1e-9  # never more closed
    assert robot.gate.ctrl.state.latched
    robot.disconnect()
