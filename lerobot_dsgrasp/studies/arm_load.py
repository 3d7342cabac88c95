"""Arm motions while holding: what the arm does to a held object, with and without hold relief.

Each case is the grasp script (teleop/script.py) with its lift replaced by a pose offset of one
or more joints from the grasp pose (the arm presses the held cube into the table, pitches or
rolls it against the pads, or drags it along a table with friction), played on
`so101_dsgrasp_sim` at the control rate. The controller never hears of the motion; the ground
truth judges: the longest run of ticks with the true strain above epsilon (damage: 5 or more,
sim/metrics.py) and whether the pads still hold the cube when the arm is back at the grasp
pose (a relief must not drop what it relieves).

Beside them, from the scene alone: the longest run of the pads' friction floor above epsilon
(their tangential load over mu, the normal force MuJoCo's stuck contact then carries whatever
the jaw does) and the longest run above epsilon an opening of the jaw could lower (the cube
between both pads, the floor below epsilon): what is relief's and what is not (docs/method.md
section 6).

    python -m lerobot_dsgrasp.studies.arm_load                # the held-out set, relief on/off
    python -m lerobot_dsgrasp.studies.arm_load --motions fresh      # then fixed_pad: run later
    python -m lerobot_dsgrasp.studies.arm_load --trace "press elbow_flex +12" --k 2000
    python -m lerobot_dsgrasp.studies.arm_load --lifts        # the arm's trigger on a plain lift
"""

from __future__ import annotations

import argparse
import warnings
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.gripper.arm_hold import Z_ARM
from lerobot_dsgrasp.robots import SO101DsgraspSim, SO101DsgraspSimConfig
from lerobot_dsgrasp.sim.metrics import DAMAGE_TICKS, longest_run_above
from lerobot_dsgrasp.teleop.script import SIM_GRASP_POSE_DEG, GraspScript, GraspScriptConfig


@dataclass(frozen=True)
class Motion:
    """A pose offset from the grasp pose (degrees per joint) the lift is replaced by."""

    name: str
    offsets: tuple[tuple[str, float], ...]
    table_friction: float = 0.0  # > 0: the cube drags on the table

    def pose(self) -> dict[str, float]:
        pose = dict(SIM_GRASP_POSE_DEG)
        for joint, deg in self.offsets:
            pose[joint] += deg
        return pose


# The reproduction first, then motions the relief was not tuned on.
REPRODUCTION = Motion("press elbow_flex +6", (("elbow_flex", 6.0),))
HELD_OUT = (
    Motion("press elbow_flex +12", (("elbow_flex", 12.0),)),
    Motion("press shoulder_lift +6", (("shoulder_lift", 6.0),)),
    Motion("press elbow +4, shoulder_lift +4", (("elbow_flex", 4.0), ("shoulder_lift", 4.0))),
    Motion("pitch wrist_flex +8", (("wrist_flex", 8.0),)),
    Motion("roll wrist_roll +15", (("wrist_roll", 15.0),)),
    Motion(
        "drag pan +10, pressed (table mu 1)", (("shoulder_pan", 10.0), ("elbow_flex", 4.0)), 1.0
    ),
)
MOTIONS = (REPRODUCTION, *HELD_OUT)
# First run after the arm's rise test and the easing barrier were chosen on the set above
# (`--motions fresh`): other directions, joints together, none of them tuned on.
FRESH = (
    Motion("press shoulder_lift +10", (("shoulder_lift", 10.0),)),
    Motion("press elbow +3, wrist_flex +4", (("elbow_flex", 3.0), ("wrist_flex", 4.0))),
    Motion("pitch wrist_flex -8", (("wrist_flex", -8.0),)),
    Motion("roll wrist_roll -15", (("wrist_roll", -15.0),)),
    Motion("press elbow +8, roll +8", (("elbow_flex", 8.0), ("wrist_roll", 8.0))),
    Motion(
        "drag pan -10, pressed (table mu 1)", (("shoulder_pan", -10.0), ("elbow_flex", 4.0)), 1.0
    ),
)
# First run after the collapse test was chosen on the fresh drag (`--motions fixed_pad`): other
# motions that shove the cube into the fixed pad, which the servo's effort never feels.
FIXED_PAD = (
    Motion(
        "drag pan -6, lift +4 (table mu 1)", (("shoulder_pan", -6.0), ("shoulder_lift", 4.0)), 1.0
    ),
    Motion(
        "drag pan -15, elbow +2 (table mu 0.5)", (("shoulder_pan", -15.0), ("elbow_flex", 2.0)), 0.5
    ),
    Motion("shove pan -8 (table mu 0)", (("shoulder_pan", -8.0),)),
    Motion(
        "shove pan -5, wrist_flex +4 (mu 1)", (("shoulder_pan", -5.0), ("wrist_flex", 4.0)), 1.0
    ),
)
SHOVES = ("drag", "shove")  # the classes the summary keeps apart: the arm moves the cube along
MOTION_SETS = {"default": MOTIONS, "fresh": FRESH, "fixed_pad": FIXED_PAD}


@dataclass
class Outcome:
    motion: str
    controller: str
    relief: bool
    diameter_mm: float
    k_n_per_m: float
    peak_true_pct: float
    peak_r_hat_pct: float
    longest_above: int  # ticks in a row with the true strain above epsilon
    relief_events: int
    arm_holds: int  # the arm's hold's retraces (gripper/arm_hold.py)
    held_after: bool  # the pads still press on the cube with the arm back at the grasp pose
    floor_run: int  # ticks in a row the pads' friction floor is above epsilon (see below)
    jaw_run: int  # ticks in a row above epsilon that an opening of the jaw could lower (below)

    @property
    def damaged(self) -> bool:
        return self.longest_above >= DAMAGE_TICKS


def run_case(
    motion: Motion,
    *,
    controller: str = "strain",
    relief: bool = True,
    diameter_mm: float = 40.0,
    k_n_per_m: float = 4000.0,
    epsilon_pct: float = 1.5,
    seed: int = 0,
    trace: list[dict] | None = None,
    scene: dict | None = None,
    arm_hold: bool = True,
    arm_hold_z: float = Z_ARM,
    **control,
) -> Outcome:
    """One case; `control`: ControllerConfig fields besides epsilon and hold_relief;
    `arm_hold`: the robot's (gripper/arm_hold.py). `trace`:
    a list that gets one row per tick (the ground truth beside what the controller reads).
    `scene`: SO101DsgraspSimConfig fields of the contact (`contact`, `object_friction`)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # k below k_min is a case here, not a mistake
        robot = SO101DsgraspSim(
            SO101DsgraspSimConfig(
                id="arm_load",
                controller=controller,
                telemetry_sidecar=False,
                object_diameter_mm=diameter_mm,
                object_k_n_per_m=k_n_per_m,
                table_friction=motion.table_friction,
                **(scene or {}),
                seed=seed,
                arm_hold=arm_hold,
                arm_hold_z=arm_hold_z,
                control=ControllerConfig(epsilon_pct=epsilon_pct, hold_relief=relief, **control),
            )
        )
    robot.connect()
    script = GraspScript(GraspScriptConfig(lift_pose_deg=motion.pose()))
    cfg = script.config
    back = sum(cfg.ticks(p) for p in ("approach", "close", "lift", "hold", "lower"))
    true, r_hat, events, holds, force_back = [], [], 0, 0, 0.0
    floor, pads = [], []
    squeeze = k_n_per_m * diameter_mm * 1e-3
    try:
        for t in range(back):
            robot.get_observation()
            robot.send_action(script.action(t))
            tel, scene = robot.telemetry, robot.scene
            loads = scene.pad_loads()
            true.append(tel[tm.TRUE_STRAIN])
            floor.append(0.5 * sum(loads.floor_n) / squeeze)
            pads.append(min(scene.pad_forces))
            if trace is not None:
                trace.append(_trace_row(t, tel, scene, loads, diameter_mm, floor[-1]))
            r_hat.append(tel[tm.STRAIN_HAT])
            events = max(events, int(tel[tm.RELIEF_EVENTS]))
            holds = max(holds, int(tel[tm.ARM_HOLD_EVENTS]))
            force_back = tel[tm.TRUE_FORCE]
    finally:
        robot.disconnect()
    true_a, floor_a, eps = np.asarray(true), np.asarray(floor), epsilon_pct / 100.0
    # a tick an opening of the jaw can lower: the object is squeezed between both pads (not
    # shoved by one, as in the drag), and the friction floor is below epsilon (else the
    # squeeze stays above epsilon wherever the jaw keeps the object between them)
    relievable = (np.asarray(pads) > 0.0) & (floor_a <= eps)
    return Outcome(
        motion=motion.name,
        controller=controller,
        relief=relief,
        diameter_mm=diameter_mm,
        k_n_per_m=k_n_per_m,
        peak_true_pct=float(true_a.max()) * 100,
        peak_r_hat_pct=float(max(r_hat)) * 100,
        longest_above=longest_run_above(true_a, epsilon_pct / 100.0),
        relief_events=events,
        arm_holds=holds,
        held_after=force_back > 0.0,
        floor_run=longest_run_above(floor_a, eps),
        jaw_run=longest_run_above(np.where(relievable, true_a, 0.0), eps),
    )


def lift(
    seed: int, arm_hold_z: float = Z_ARM, k_n_per_m: float = 4000.0, hold_s: float | None = None
) -> tuple[float, int]:
    """The grasp script's own lift (no load from outside; `hold_s`: its hold at the top, None:
    the script's): how far the cube rose (mm) and how many times the arm's hold went back,
    the cost of its trigger (docs/method.md section 6)."""
    robot = SO101DsgraspSim(
        SO101DsgraspSimConfig(
            id="arm_load_lift",
            telemetry_sidecar=False,
            object_diameter_mm=None,
            object_k_n_per_m=k_n_per_m,
            seed=seed,
            arm_hold_z=arm_hold_z,
        )
    )
    robot.connect()
    config = GraspScriptConfig() if hold_s is None else GraspScriptConfig(hold_s=hold_s)
    script = GraspScript(config)
    z, holds = [], 0
    try:
        for t in range(script.config.cycle_ticks):
            robot.get_observation()
            robot.send_action(script.action(t))
            z.append(float(robot.scene.object_pos[2]))
            holds = max(holds, int(robot.telemetry[tm.ARM_HOLD_EVENTS]))
    finally:
        robot.disconnect()
    return (max(z) - z[0]) * 1e3, holds


def _trace_row(t, tel, scene, loads, diameter_mm, floor) -> dict:
    return {
        "tick": t,
        "true %": tel[tm.TRUE_STRAIN] * 100,
        "hooke %": sum(loads.penetration_m) / (diameter_mm * 1e-3) * 100,
        "floor %": floor * 100,
        "r_hat %": tel[tm.STRAIN_HAT] * 100,
        "gap mm": tel[tm.GAP_MM],
        "relief mm": tel[tm.RELIEF_MM],
        "acts": tel[tm.RELIEF_EVENTS],
        "arm held": tel[tm.ARM_HOLD],
        "F fixed N": scene.pad_forces[0],
        "F moving N": scene.pad_forces[1],
        "pen fixed mm": loads.penetration_m[0] * 1e3,
        "pen moving mm": loads.penetration_m[1] * 1e3,
    }


def print_trace(rows: list[dict], first: int, last: int) -> None:
    """Ticks first..last of a trace: true strain, the Hookean compression the pads' penetration
    makes, the friction floor and r_hat (%), the jaw, relief, the pads' forces."""
    print(" ".join(f"{k:>13s}" for k in rows[0]))
    for row in rows[first : last + 1]:
        print(" ".join(f"{v:13.3f}" if isinstance(v, float) else f"{v:13d}" for v in row.values()))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--controllers", nargs="+", default=["strain", "fixed_high"])
    p.add_argument("--diameters", nargs="+", type=float, default=[35.0, 40.0, 45.0])
    p.add_argument("--k", nargs="+", type=float, default=[2000.0, 4000.0])
    p.add_argument("--relief_window_ticks", type=int, default=3)
    p.add_argument("--relief_max_open_pct", type=float, default=6.0)
    p.add_argument("--relief_min_window_ticks", type=int, default=None)
    p.add_argument("--motions", default="default", help="default, fresh or fixed_pad")
    p.add_argument("--trace", default=None, help="one motion's name: print its ticks instead")
    p.add_argument("--trace_ticks", nargs=2, type=int, default=[70, 100])
    p.add_argument("--no_relief", action="store_true", help="the trace without hold relief")
    p.add_argument("--epsilon_pct", type=float, default=1.5, help="the trace's epsilon")
    p.add_argument("--contact", default="paper", help="the scene's friction settings by name")
    p.add_argument("--object_friction", type=float, default=5.0, help="the pads' friction on it")
    p.add_argument("--no_arm_hold", action="store_true", help="the robot's arm hold off")
    p.add_argument("--arm_hold_z", type=float, default=Z_ARM, help="the arm's own trigger's z")
    p.add_argument("--lifts", action="store_true", help="the script's own lifts, z 0-3")
    p.add_argument("--lift_hold_s", type=float, default=None, help="--lifts: the top's hold")
    args = p.parse_args(argv)
    if args.motions not in MOTION_SETS:
        p.error(f"--motions={args.motions!r} is invalid; accepted: {', '.join(MOTION_SETS)}")
    if args.lifts:
        for z in (0.0, 1.0, 2.0, 3.0):
            out = [lift(seed, z, hold_s=args.lift_hold_s) for seed in (3, 4, 5)]
            print(f"arm_hold_z {z:g}: rise " + ", ".join(f"{r:.1f} mm ({h} holds)" for r, h in out))
        return 0
    scene = dict(contact=args.contact, object_friction=args.object_friction)
    control = dict(
        arm_hold=not args.no_arm_hold,
        arm_hold_z=args.arm_hold_z,
        relief_window_ticks=args.relief_window_ticks,
        relief_max_open_pct=args.relief_max_open_pct,
        relief_min_window_ticks=args.relief_min_window_ticks,
    )
    if args.trace is not None:
        by_name = {m.name: m for ms in MOTION_SETS.values() for m in ms}
        if args.trace not in by_name:
            p.error(f"--trace={args.trace!r} is invalid; accepted: {', '.join(by_name)}")
        rows: list[dict] = []
        o = run_case(
            by_name[args.trace],
            controller=args.controllers[0],
            relief=not args.no_relief,
            diameter_mm=args.diameters[0],
            k_n_per_m=args.k[0],
            epsilon_pct=args.epsilon_pct,
            trace=rows,
            scene=scene,
            allow_below_floor=True,  # a lower epsilon is how the trace holds the jaw wider
            **control,
        )
        print_trace(rows, *args.trace_ticks)
        print(o)
        return 0
    variants = [
        (c, r) for c in args.controllers for r in ((True, False) if c == "strain" else (False,))
    ]
    cases = [
        (m, c, r, d, k)
        for m in MOTION_SETS[args.motions]
        for c, r in variants
        for d in args.diameters
        for k in args.k
    ]
    rows = [
        run_case(m, controller=c, relief=r, diameter_mm=d, k_n_per_m=k, scene=scene, **control)
        for m, c, r, d, k in tqdm(cases, desc="arm motions")
    ]
    print(
        f"{'motion':36s} {'controller':16s} {'D':>4s} {'k':>5s} {'peak true':>9s} {'run':>4s} "
        f"{'events':>6s} {'arm':>3s} held {'floor':>5s} {'jaw':>4s}"
    )
    for o in rows:
        label = o.controller + (" + relief" if o.relief else "")
        print(
            f"{o.motion:36s} {label:16s} {o.diameter_mm:4.0f} {o.k_n_per_m:5.0f} "
            f"{o.peak_true_pct:8.2f}% {o.longest_above:4d} {o.relief_events:6d} {o.arm_holds:3d} "
            f"{'yes' if o.held_after else ' NO'} {o.floor_run:5d} {o.jaw_run:4d}"
        )
    for c, r in variants:
        sub = [o for o in rows if o.controller == c and o.relief == r]
        label = c + (" + relief" if r else "")
        print(
            f"{label}: {sum(o.damaged for o in sub)} of {len(sub)} cases damaged (true strain "
            f"above epsilon for {DAMAGE_TICKS}+ ticks), longest run "
            f"{max(o.longest_above for o in sub)} ticks, "
            f"{sum(not o.held_after for o in sub)} not held after"
        )
    summarize(rows, variants, args.k)
    return 0


def summarize(rows: list[Outcome], variants, ks) -> None:
    """Per controller and k: the presses, pitches and rolls apart from the drags, how many
    broke the damage rule where an opening of the jaw could have lowered the strain (jaw run
    5+), and the cases relief lost that the hold alone kept."""
    print("\nby class (press / pitch / roll apart from the drags):")
    kept = {
        (o.controller, o.motion, o.diameter_mm, o.k_n_per_m): o.held_after
        for o in rows
        if not o.relief
    }
    for c, r in variants:
        for k in ks:
            sub = [o for o in rows if (o.controller, o.relief, o.k_n_per_m) == (c, r, k)]
            for group, members in (
                ("press/pitch/roll", [o for o in sub if not o.motion.startswith(SHOVES)]),
                ("drag/shove", [o for o in sub if o.motion.startswith(SHOVES)]),
            ):
                if not members:
                    continue
                broke = [o for o in members if o.damaged]
                lost = sum(
                    kept.get((c, o.motion, o.diameter_mm, k), False) and not o.held_after
                    for o in members
                )
                print(
                    f"  {c + (' + relief' if r else ''):16s} k {k:5.0f} {group:16s} damaged "
                    f"{len(broke)} of {len(members)}, longest run "
                    f"{max(o.longest_above for o in members)}, of the damaged: jaw run 5+ "
                    f"{sum(o.jaw_run >= DAMAGE_TICKS for o in broke)}, friction floor 5+ "
                    f"{sum(o.floor_run >= DAMAGE_TICKS for o in broke)}; not held after "
                    f"{sum(not o.held_after for o in members)}"
                    + (f" (held without relief: {lost})" if r else "")
                )


if __name__ == "__main__":
    raise SystemExit(main())
