"""The simulated scene behind the registers of LeRobot's bus, so that the robot's `BusGuard`
(robots/bus_guard.py) reads and writes the simulated arm as it does the real one."""

from __future__ import annotations

import math

from lerobot.robots.robot import Robot

from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.sim import drive

from ..bus_guard import STATUS_REGISTER
from ..holding_reads import CURRENT_UNIT_A

ARM = tm.MOTORS[:-1]
GRIPPER = "gripper"
GRIPPER_POS = "gripper.pos"


class SimBus:
    """The scene behind the registers of LeRobot's bus (sync_read / sync_write), in the
    robot's units: arm joints in degrees, the gripper 0-100 over its joint range. `robot`: the
    SO101DsgraspSim it serves (its scene, gate and unit maps)."""

    def __init__(self, robot: Robot):
        self.robot = robot

    def sync_read(self, data_name, motors=None, *, normalize=True, num_retry=0):
        scene = self.robot.scene
        if data_name == "Present_Position":
            q = scene.joint_positions
            values = {name: math.degrees(float(q[i])) for i, name in enumerate(ARM)}
            values[GRIPPER] = self.robot._units(float(q[-1]))
            return values
        if data_name == "Present_Load":
            return {GRIPPER: float(scene.effort)}
        if data_name == "Present_Current":
            return {GRIPPER: drive.current_a(self.robot.drive_torque_nm()) / CURRENT_UNIT_A}
        if data_name == STATUS_REGISTER:
            return {GRIPPER: 0}
        raise KeyError(data_name)  # no Present_Temperature: the simulation models none

    def sync_write(self, data_name, values, *, normalize=True, num_retry=0) -> None:
        if data_name != "Goal_Position":
            raise KeyError(data_name)
        scene, robot = self.robot.scene, self.robot
        goal = scene.arm_goal
        for i, name in enumerate(ARM):
            if name in values:
                goal[i] = math.radians(float(values[name]))
        scene.set_arm_goal(goal)
        if GRIPPER in values:
            written = float(values[GRIPPER])
            # the goal as the controller asked it, before the gate's and the bus's raw grid:
            # the drive's friction offset follows the request (sim/effort.py)
            asked = robot.gate.goal_as_asked if robot.gate.goal_grid else None
            requested = written if asked is None else asked
            scene.set_gripper_goal(
                robot._q(robot._as_the_bus_writes(written)), requested_q=robot._q(requested)
            )
