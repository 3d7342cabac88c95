"""Per-tick cost of the dsgrasp robots, and whether lerobot-record's loop keeps 50 Hz.

    .venv/bin/python benchmarks/bench_robot.py                 # about 2 minutes
    .venv/bin/python benchmarks/bench_robot.py --quick         # a few seconds
    .venv/bin/python benchmarks/bench_robot.py --cpu_load=2    # with 2 busy processes beside it

1. so101_dsgrasp_sim: get_observation + send_action per 50 Hz tick, driven by the scripted
   teleoperator (grasp, lift, hold, lower, open, respawn), split into the two calls; the
   telemetry sidecar's share of it (its observe + act, on the same dicts).
2. so101_dsgrasp against a mocked SerialMotorsBus (lerobot_dsgrasp.robots.fake_bus): the
   CPU time it adds per tick over LeRobot's plain SOFollower on the same fake bus, and the
   bus round trips per tick (the real cost on hardware is one extra sync_read a tick).
3. The simulated camera: render time per frame by resolution, shadows and what is drawn
   (the collision primitives, the default, or the arm's visual meshes), on the GL backend in
   force (MUJOCO_GL; EGL by default where Mesa's libEGL is installed).
4. so101_dsgrasp_sim with a 320x240 camera: the whole tick (observation + render + action).
5. LeRobot's own record_loop (lerobot.scripts.lerobot_record) recording the simulated robot
   into a dataset at 50 Hz, episode after episode with save_episode between them as
   lerobot-record does, without and with a 320x240 camera: the loop's work per tick against
   the 20 ms budget (an overrun is a tick whose work exceeds it), the rate achieved, the
   longest pause between two teleop calls inside an episode and the save pause between
   episodes (the scripted teleop restarts on the latter only), and the grasps per episode.

Timings are printed with the machine they ran on; nothing is asserted.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path
from unittest import mock

import numpy as np

os.environ.setdefault("HF_HUB_OFFLINE", "1")
from lerobot_dsgrasp.robots.so101_dsgrasp_sim.camera import choose_gl_backend  # noqa: E402

choose_gl_backend()  # before machine() imports mujoco: EGL where available, as the robot does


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

    tmp = tempfile.mkdtemp()
    robot = SO101DsgraspSim(
        SO101DsgraspSimConfig(id="bench", object_diameter_mm=None, telemetry_dir=tmp)
    )
    teleop = ScriptedGraspTeleop(ScriptedGraspTeleopConfig(restart_after_gap_s=None, repeat=True))
    t = time.perf_counter()
    robot.connect()
    connect_s = time.perf_counter() - t
    teleop.connect()
    obs_t, act_t, tick_t, samples = [], [], [], []
    for i in range(n_ticks):
        t0 = time.perf_counter()
        obs = robot.get_observation()
        t1 = time.perf_counter()
        action = teleop.get_action()
        robot.send_action(action)
        t2 = time.perf_counter()
        obs_t.append(t1 - t0)
        act_t.append(t2 - t1)
        tick_t.append(t2 - t0)
        if i % 10 == 0:
            samples.append((obs, robot.telemetry, action))
    robot.disconnect()
    side = bench_sidecar(samples, n_ticks)
    shutil.rmtree(tmp, ignore_errors=True)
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
    print(f"    of it the sidecar (observe + act, write + flush) {stats_us(side)}")


def bench_sidecar(samples, n_ticks: int) -> list[float]:
    """The telemetry sidecar alone, fed the robot's own observation/telemetry/action dicts."""
    from lerobot_dsgrasp.gripper.sidecar import SidecarWriter

    obs0, tel0, act0 = samples[0]
    state = [k for k, v in obs0.items() if isinstance(v, float)]
    with tempfile.TemporaryDirectory() as tmp:
        w = SidecarWriter(
            tmp,
            robot_type="bench",
            robot_id="b",
            state_names=state,
            action_names=list(act0),
            manifest={},
        )
        out = []
        for i in range(n_ticks):
            obs, tel, act = samples[i % len(samples)]
            t0 = time.perf_counter()
            w.observe(obs, tel)
            w.act(act)
            out.append(time.perf_counter() - t0)
        w.close()
    return out


def bench_camera(n_frames: int) -> None:
    from lerobot_dsgrasp.robots.so101_dsgrasp_sim.camera import SimCamera
    from lerobot_dsgrasp.sim.scene import GraspScene
    from lerobot_dsgrasp.sim.scene_config import ObjectParams, SceneConfig

    print(
        f"\n[3] simulated camera, MUJOCO_GL={os.environ.get('MUJOCO_GL')}, {n_frames} frames each"
    )
    cases = [
        (320, 240, False, False),
        (640, 480, False, False),
        (320, 240, True, False),
        (320, 240, False, True),
        (640, 480, False, True),
        (640, 480, True, True),
    ]
    for w, h, shadows, meshes in cases:
        scene = GraspScene(SceneConfig())
        scene.reset(ObjectParams(k_n_per_m=4000.0, diameter_m=0.04), seed=0)
        cam = SimCamera(w, h, None, shadows=shadows, meshes=meshes)
        cam.connect(scene)
        for _ in range(3):
            cam.read_latest()
        n = n_frames if not meshes else max(5, n_frames // 10)
        t = []
        for _ in range(n):
            t0 = time.perf_counter()
            cam.read_latest()
            t.append(time.perf_counter() - t0)
        cam.disconnect()
        what = "visual meshes" if meshes else "collision geometry"
        print(
            f"    {w}x{h} {what:18s} shadows {'on ' if shadows else 'off'}  "
            f"mean {np.mean(t) * 1e3:6.2f} ms  p99 {np.percentile(t, 99) * 1e3:6.2f} ms  "
            f"= {1 / np.mean(t):5.0f} Hz"
        )


def bench_sim_camera(n_ticks: int) -> None:
    from lerobot_dsgrasp.robots import SO101DsgraspSim, SO101DsgraspSimConfig
    from lerobot_dsgrasp.teleop import ScriptedGraspTeleop, ScriptedGraspTeleopConfig

    with tempfile.TemporaryDirectory() as tmp:
        robot = SO101DsgraspSim(
            SO101DsgraspSimConfig(
                id="bench", camera=True, camera_width=320, camera_height=240, telemetry_dir=tmp
            )
        )
        teleop = ScriptedGraspTeleop(
            ScriptedGraspTeleopConfig(restart_after_gap_s=None, repeat=True)
        )
        robot.connect()
        teleop.connect()
        tick_t = []
        for _ in range(n_ticks):
            t0 = time.perf_counter()
            robot.get_observation()
            robot.send_action(teleop.get_action())
            tick_t.append(time.perf_counter() - t0)
        robot.disconnect()
    print(f"\n[4] so101_dsgrasp_sim with a 320x240 camera, {n_ticks} ticks")
    print(f"    tick (observation + render + action) {stats_us(tick_t)}")
    print(f"    ticks over 20 ms: {sum(t > 0.020 for t in tick_t)} of {n_ticks}")


def bench_hardware(n_ticks: int) -> None:
    from lerobot.robots.so_follower import SOFollower, SOFollowerRobotConfig

    from lerobot_dsgrasp.robots import SO101Dsgrasp, SO101DsgraspConfig
    from lerobot_dsgrasp.robots.fake_bus import BUS_CLASS, FakeFeetechBus, ScriptedGripper, attach

    bus_path = BUS_CLASS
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
    print(f"\n[2] real-robot type on a mocked SerialMotorsBus, {n_ticks} ticks")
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
        "added bus traffic: 2 sync_reads (gripper): Present_Load, Status"
    )


def bench_record_loop(episode_s: float, n_episodes: int, camera: bool) -> None:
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

    tmp = Path(tempfile.mkdtemp())
    cam = {"camera": True, "camera_width": 320, "camera_height": 240} if camera else {}
    robot = SO101DsgraspSim(SO101DsgraspSimConfig(id="bench", telemetry_dir=str(tmp), **cam))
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
    ds = LeRobotDataset.create(
        "local/bench",
        50,
        root=tmp / "ds",
        robot_type=robot.name,
        features=features,
        use_videos=False,
        image_writer_threads=4 if camera else 0,  # lerobot-record's default, per camera
    )
    robot.connect()
    teleop.connect()
    starts, ends, calls = [], [], []
    get_obs, add_frame, get_action = robot.get_observation, ds.add_frame, teleop.get_action

    def observe():
        starts.append(time.perf_counter())
        return get_obs()

    def add(frame):
        add_frame(frame)
        ends.append(time.perf_counter())

    def act():
        calls.append(time.perf_counter())
        return get_action()

    robot.get_observation, ds.add_frame, teleop.get_action = observe, add, act
    inside, saves, frames, walls = [], [], [], []
    for _ in range(n_episodes):
        first = len(calls)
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
            control_time_s=episode_s,
            single_task="bench",
        )
        walls.append(time.perf_counter() - t0)
        frames.append(len(calls) - first)
        inside.append(float(np.diff(calls[first:]).max()))
        t_save = time.perf_counter()
        ds.save_episode()
        saves.append(time.perf_counter() - t_save)
    ds.finalize()
    robot.disconnect()
    grasps = _grasps_per_episode(tmp, ds.root)
    shutil.rmtree(tmp, ignore_errors=True)
    work = [e - s for s, e in zip(starts, ends, strict=False)]
    periods = np.diff(starts)
    overruns = sum(w > 0.020 for w in work)
    what = "with a 320x240 camera" if camera else "no camera"
    print(
        f"\n[5] LeRobot record_loop, so101_dsgrasp_sim + dsgrasp_scripted, {what}, "
        f"{n_episodes} x {episode_s:g} s at 50 Hz"
    )
    print(f"    loop work per tick (obs .. add_frame) {stats_us(work)}")
    print(f"    overruns (work > 20 ms): {overruns} of {len(work)}")
    rates = [f / w for f, w in zip(frames, walls, strict=True)]
    print(
        f"    frames per episode {frames} = {min(rates):.2f}-{max(rates):.2f} Hz; period p50 "
        f"{np.percentile(periods, 50) * 1e3:.2f} ms, "
        f"p99 {np.percentile(periods, 99) * 1e3:.2f} ms "
        f"(LeRobot sleeps with time.sleep on Linux; its overshoot sets the gap to 50 Hz)"
    )
    script = ScriptedGraspTeleopConfig()
    print(
        f"    longest pause between two teleop calls inside an episode {max(inside) * 1e3:.0f} "
        f"ms; save_episode {min(saves) * 1e3:.0f}-{max(saves) * 1e3:.0f} ms (the scripted "
        f"teleop restarts after {script.restart_after_gap_s:g} s)"
    )
    print(
        f"    grasps per episode {grasps}; the script needs {script.cycle_ticks} ticks, the "
        f"slowest episode had {min(frames)}"
    )


def _grasps_per_episode(sidecars: Path, root: Path) -> list[int]:
    """Grasps the controller started in each episode, from the dataset and its sidecar."""
    from lerobot_dsgrasp.audit.dataset import load_dataset
    from lerobot_dsgrasp.audit.episode import audit_episode
    from lerobot_dsgrasp.audit.telemetry import attach_telemetry

    info, traces = load_dataset(root)
    traces, _ = attach_telemetry(info, traces, sidecars)
    return [sum(a.grasp >= 0 for a in audit_episode(t)) for t in traces]


def cpu_hogs(n: int) -> list[multiprocessing.Process]:
    procs = [multiprocessing.Process(target=_spin, daemon=True) for _ in range(n)]
    for p in procs:
        p.start()
    return procs


def _spin() -> None:
    while True:
        pass


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="short runs, for a smoke test")
    parser.add_argument(
        "--cpu_load", type=int, default=0, help="busy processes to run beside the benchmark"
    )
    args = parser.parse_args()
    hogs = cpu_hogs(args.cpu_load)
    try:
        print("machine:", machine(), f"+ {args.cpu_load} busy processes" if hogs else "")
        bench_sim(300 if args.quick else 3000)
        bench_hardware(400 if args.quick else 4000)
        bench_camera(20 if args.quick else 200)
        bench_sim_camera(100 if args.quick else 1500)
        for camera in (False, True):
            bench_record_loop(2.0 if args.quick else 6.0, 2 if args.quick else 4, camera)
    finally:
        for p in hogs:  # only the processes this run started
            p.terminate()
            p.join()


if __name__ == "__main__":
    main()
