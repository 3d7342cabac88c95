"""Why a `lerobot-eval` episode on `dsgrasp_sim` broke the damage rule, tick by tick.

lerobot-eval keeps per-episode metrics only. This runs LeRobot's own eval (its `main`, its
arguments after `--`) in one process (`--eval.use_async_envs=false` is added) with the env's
step wrapped to keep, per tick, the controller's telemetry beside the scene's ground truth: each
pad's force, the pads' friction floor (sim/pads.py `pad_loads`) and the cube's rise. It prints
the ticks around one seed's longest run of the true strain above epsilon.

Run (docs/lerobot.md, "A policy, end to end"):
    python examples/eval_trace.py --seed 1003 -- \
        --policy.path=outputs/walkthrough/train/checkpoints/last/pretrained_model \
        --policy.device=cpu --env.type=dsgrasp_sim --env.camera=true --env.camera_width=64 \
        --env.camera_height=48 --eval.n_episodes=8 --eval.batch_size=2 \
        --output_dir=outputs/walkthrough/eval_trace
"""

import argparse
import sys

from lerobot_dsgrasp.envs import grasp_env
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.sim.metrics import DAMAGE_TICKS

COLUMNS = ("t", "true %", "r_hat %", "floor %", "relief mm", "acts", "gap mm", "F fixed N",
           "F moving N", "rise mm", "wrist_flex", "arm held", "elbow req")  # fmt: skip


def record(rows: dict[int, list[tuple]]):
    """Wrap the env's step so that every tick appends its row under the episode's seed."""
    step = grasp_env.GraspLiftEnv.step

    def traced(self, action):
        out = step(self, action)
        tel, scene, obj = self.robot.telemetry, self.robot.scene, self.robot.scene.obj
        squeeze = obj.k_n_per_m * obj.diameter_m
        rows.setdefault(self._seed, []).append(
            (
                self._t,
                tel[tm.TRUE_STRAIN] * 100,
                tel[tm.STRAIN_HAT] * 100,
                50 * sum(scene.pad_loads().floor_n) / squeeze,
                tel[tm.RELIEF_MM],
                tel[tm.RELIEF_EVENTS],
                tel[tm.GAP_MM],
                *scene.pad_forces,
                (float(scene.object_pos[2]) - self._cube_z0) * 1e3,
                float(action[3]),
                tel[tm.ARM_HOLD],
                float(action[2]),
            )
        )
        return out

    grasp_env.GraspLiftEnv.step = traced


def longest_run(rows: list[tuple], epsilon_pct: float) -> tuple[int, int]:
    """(length, last index) of the longest run of ticks with the true strain above epsilon."""
    best = end = run = 0
    for i, row in enumerate(rows):
        run = run + 1 if row[1] > epsilon_pct else 0
        if run > best:
            best, end = run, i
    return best, end


def main() -> int:
    argv = sys.argv[1:]
    ours, theirs = (
        (argv[: argv.index("--")], argv[argv.index("--") + 1 :]) if "--" in argv else (argv, [])
    )
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seed", type=int, required=True, help="the episode's seed (eval's 1000 + i)")
    p.add_argument("--epsilon_pct", type=float, default=1.5)
    p.add_argument("--before", type=int, default=8, help="ticks shown before the run")
    p.add_argument("--all", action="store_true", help="every tick of the episode")
    args = p.parse_args(ours)
    rows: dict[int, list[tuple]] = {}
    record(rows)
    from lerobot.scripts.lerobot_eval import main as lerobot_eval

    sys.argv = ["lerobot-eval", *theirs, "--eval.use_async_envs=false"]
    lerobot_eval()
    if args.seed not in rows:
        raise SystemExit(f"--seed={args.seed} is invalid; accepted: one of {sorted(rows)}")
    ticks = rows[args.seed]
    n, end = longest_run(ticks, args.epsilon_pct)
    print(f"seed {args.seed}: longest run above {args.epsilon_pct:g} % {n} ticks (damage: "
          f"{DAMAGE_TICKS}+), ending at tick {ticks[end][0]}")  # fmt: skip
    print(" ".join(f"{c:>10s}" for c in COLUMNS))
    shown = ticks if args.all else ticks[max(0, end - n - args.before) : end + 3]
    for row in shown:
        print(" ".join(f"{v:10.2f}" for v in row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
