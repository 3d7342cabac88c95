"""Per-tick cost of the dsgrasp robots, and whether lerobot-record's loop keeps 50 Hz.

    .venv/bin/python benchmarks/bench_robot.py            # about 1 minute
    .venv/bin/python benchmarks/bench_robot.py --quick    # a few seconds

1. so101_dsgrasp_sim: get_observation + send_action per 50 Hz tick, driven by the scripted
   teleoperator (grasp, lift, hold, lower, open, respawn), split into the two calls.
2. so101_dsgrasp against a mocked FeetechMotorsBus (lerobot_dsgrasp.robots.fake_bus): the
   CPU time it adds per tick over LeRobot's plain SOFollower on the same fake bus, and the
   bus round trips per tick (the real cost on hardware is one extra sync_read a tick).
3. LeRobot's own record_loop (lerobot.scripts.lerobot_record) recording the simulated robot
   into a dataset at 50 Hz: the loop's work per tick against the 20 ms budget (an overrun is
   a tick whose work exceeds it) and the rate achieved including LeRobot's sleep.

Timings are printed with the machine they ran on; nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path
from unittest import mock

import numpy as np

os.environ.setdefault("HF_HUB_OFFLINE", "1")


def machine() -> str:
    import mujoco
    from lerobot import __version__ as lerobot_version
    from machine import describe  # benchmarks/machine.py, shared by the benchmarks

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (
        f"{describe()}, load avg {load:.2f}, mujoco {mujoco.__version__}, lerobot {lerobot_version}"
    )


def stats_us(samples: list[float]) -> str:
    a = np.asarray(samples) * 1e6
    return (
        f"mean {a.mean():7.1f} us  p50 {np.percentile(a, 50):7.1f}  p99 {np.percentile(a, 99):7.1f}"
        f"  max {a.max():8.1f}"
    )


def bench_sim(n_ticks: int) -> None:
    from lerobot_dsgrasp.robots import SO101DsgraspSim, SO101DsgraspSimConfig
    from lerobot_dsgrasp.teleop import ScriptedGraspTeleop, ScriptedGraspTeleopConfig

    robot = SO101DsgraspSim(SO101DsgraspSimConfig(id="bench", object_diameter_mm=None))
    teleop = ScriptedGraspTeleop(ScriptedGraspTeleopConfig(restart_after_gap_s=None))
    t = time.perf_counter()
    robot.connect()
    connect_s = time.perf_counter() - t
    teleop.connect()
    obs_t, act_t, tick_t = [], [], []
    for _ in range(n_ticks):
        t0 = time.perf_counter()
        robot.get_observation()
        t1 = time.perf_counter()
        robot.send_action(teleop.get_action())
        t2 = time.perf_counter()
        obs_t.append(t1 - t0)
        act_t.append(t2 - t1)
        tick_t.append(t2 - t0)
    robot.disconnect()
    print(
        f"\n[1] so101_dsgrasp_sim, {n_ticks} ticks ({robot.n_objects} cubes), "
        f"connect {connect_s:.2f} s"
    )
    print(f"    get_observation  {stats_us(obs_t)}")
    print(f"    send_action      {stats_us(act_t)}  (10 physics steps of 2 ms)")
    print(
        f"    tick             {stats_us(tick_t)}  "
        f"-> {20e-3 / statistics.mean(tick_t):.0f}x real time"
    )


def bench_hardware(n_ticks: int) -> None:
    from lerobot.robots.so_follower import SOFollower, SOFollowerRobotConfig

    from lerobot_dsgrasp.robots import SO101Dsgrasp, SO101DsgraspConfig
    from lerobot_dsgrasp.robots.fake_bus import FakeFeetechBus, ScriptedGripper, attach

    bus_path = "lerobot.robots.so_follower.so_follower.FeetechMotorsBus"
    arm = {
        f"{m}.pos": 0.0
        for m in ("shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll")
    }
    results = {}
    with tempfile.TemporaryDirectory() as cal:
        for name in ("SOFollower", "SO101Dsgrasp"):
            fake = FakeFeetechBus(gripper=ScriptedGripper(start_pos=36.0, contact_pos=30.0))
            with mock.patch(bus_path) as bus_cls:
                if name == "SOFollower":
                    robot = SOFollower(
                        SOFollowerRobotConfig(port="/dev/fake", id="b", calibration_dir=Path(cal))
                    )
                else:
                    robot = SO101Dsgrasp(
                        SO101DsgraspConfig(port="/dev/fake", id="b", calibration_dir=Path(cal))
                    )
                bus = attach(bus_cls, fake)
                robot.connect(calibrate=False)
                ticks = []
                for i in range(n_ticks):
                    t0 = time.perf_counter()
                    robot.get_observation()
                    # close for 300 ticks (warm-up, approach, squeeze, hold), then open
                    robot.send_action({**arm, "gripper.pos": 0.0 if i % 400 < 300 else 40.0})
                    ticks.append(time.perf_counter() - t0)
                reads = bus.sync_read.call_count / n_ticks
                writes = bus.sync_write.call_count / n_ticks
            results[name] = (ticks, reads, writes)
    base, ours = results["SOFollower"], results["SO101Dsgrasp"]
    added = statistics.mean(ours[0]) - statistics.mean(base[0])
    print(f"\n[2] real-robot type on a mocked FeetechMotorsBus, {n_ticks} ticks")
    print(
        f"    SOFollower      {stats_us(base[0])}  "
        f"bus: {base[1]:.0f} sync_read + {base[2]:.0f} sync_write / tick"
    )
    print(
        f"    SO101Dsgrasp    {stats_us(ours[0])}  "
        f"bus: {ours[1]:.0f} sync_read + {ours[2]:.0f} sync_write / tick"
    )
    print(
        f"    added CPU per tick {added * 1e6:.1f} us; "
        "added bus traffic: 1 sync_read of Present_Load (gripper)"
    )


def bench_record_loop(seconds: float) -> None:
    from lerobot.datasets import (
        LeRobotDataset,
        aggregate_pipeline_dataset_features,
        create_initial_features,
    )
    from lerobot.processor import make_default_processors
    from lerobot.scripts.lerobot_record import record_loop
    from lerobot.utils.feature_utils import combine_feature_dicts

    from lerobot_dsgrasp.robots import SO101DsgraspSim, SO101DsgraspSimConfig
    from lerobot_dsgrasp.teleop import ScriptedGraspTeleop, ScriptedGraspTeleopConfig

    robot = SO101DsgraspSim(SO101DsgraspSimConfig(id="bench"))
    teleop = ScriptedGraspTeleop(ScriptedGraspTeleopConfig())
    tele_p, robot_p, obs_p = make_default_processors()
    features = combine_feature_dicts(
        aggregate_pipeline_dataset_features(
            pipeline=tele_p,
            initial_features=create_initial_features(action=robot.action_features),
            use_videos=False,
        ),
        aggregate_pipeline_dataset_features(
            pipeline=obs_p,
            initial_features=create_initial_features(observation=robot.observation_features),
            use_videos=False,
        ),
    )
    with tempfile.TemporaryDirectory() as tmp:
        ds = LeRobotDataset.create(
            "local/bench",
            50,
            root=Path(tmp) / "ds",
            robot_type=robot.name,
            features=features,
            use_videos=False,
        )
        robot.connect()
        teleop.connect()
        starts, ends = [], []
        get_obs, add_frame = robot.get_observation, ds.add_frame

        def observe():
            starts.append(time.perf_counter())
            return get_obs()

        def add(frame):
            add_frame(frame)
            ends.append(time.perf_counter())

        robot.get_observation = observe
        ds.add_frame = add
        t0 = time.perf_counter()
        record_loop(
            robot=robot,
            events={"exit_early": False},
            fps=50,
            teleop_action_processor=tele_p,
            robot_action_processor=robot_p,
            robot_observation_processor=obs_p,
            dataset=ds,
            teleop=teleop,
            control_time_s=seconds,
            single_task="bench",
        )
        wall = time.perf_counter() - t0
        t_save = time.perf_counter()
        ds.save_episode()
        save_s = time.perf_counter() - t_save
        ds.finalize()
        robot.disconnect()
    work = [e - s for s, e in zip(starts, ends, strict=False)]
    periods = np.diff(starts)
    overruns = sum(w > 0.020 for w in work)
    print(
        f"\n[3] LeRobot record_loop, so101_dsgrasp_sim + dsgrasp_scripted, {seconds:.0f} s at 50 Hz"
    )
    print(f"    loop work per tick (obs .. add_frame) {stats_us(work)}")
    print(f"    overruns (work > 20 ms): {overruns} of {len(work)}")
    print(
        f"    frames {len(starts)} in {wall:.2f} s = {len(starts) / wall:.2f} Hz; period p50 "
        f"{np.percentile(periods, 50) * 1e3:.2f} ms, "
        f"p99 {np.percentile(periods, 99) * 1e3:.2f} ms, max {periods.max() * 1e3:.2f} ms "
        f"(LeRobot sleeps with time.sleep on Linux; its overshoot sets the gap to 50 Hz)"
    )
    print(f"    save_episode {save_s * 1e3:.0f} ms (the pause the scripted teleop restarts on)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="short runs, for a smoke test")
    args = parser.parse_args()
    print("machine:", machine())
    bench_sim(300 if args.quick else 3000)
    bench_hardware(400 if args.quick else 4000)
    bench_record_loop(2.0 if args.quick else 20.0)


if __name__ == "__main__":
    main()
