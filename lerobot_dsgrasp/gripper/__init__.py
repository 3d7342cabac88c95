"""The gripper command path that both robots and the processor step share.

Plain Python on top of the control core (no lerobot, no mujoco):

- `gate`: a gripper request in, the goal position actually sent out, through the controller;
- `config`: the config fields the robots and the processor step share (`DsgraspGripperConfig`);
- `jaw`: gripper position (LeRobot's 0-100 units) to jaw gap and back;
- `telemetry`: the observation keys the controller reports (`dsgrasp.*`, `gripper.effort`).
"""
