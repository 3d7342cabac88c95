"""Closing time from a wide-open jaw (issue 22; docs/method.md section 5): from 30 mm of free
travel at the binding corner (k = 2000 N/m, D = 35 mm, the paper's noise) on the analytic
plant, the simulated time from the close's first tick to its commit, with the default approach
(v_close all the way) and the fast free-space approach with and without its impact cap, at
epsilon 1.4 % (the corner's floor) and above. Targets at 1.4 %: median <= 2.0 s, 95th
percentile <= 3.0 s, every close committed, none above epsilon.

With --impacts it prints instead the largest true strain of contacts met during the fast part
(an object larger than declared resting on the fixed pad, the declared one held off it by an
obstacle, at k = 2000 and 6000 N/m, the reading on time or a tick late), capped and not.

With --plot=PNG it also draws the capped approach's median and 95th-percentile commit times
and its speed-up over the default close against epsilon, with the robot's defaults
(gripper.config.hardware_control_defaults: its sensor, epsilon 2 %, D = 40 +- 1 mm, met at
k = 2000 N/m from the same 30 mm of free travel) as a point of its own.

With --size_plan it prints what a plan by the gap could give instead (docs/method.md section
5): the speed v(g) = (epsilon g - c_hit) / T at which an unexpected contact with an object of
size >= g resting on the fixed pad, met at gap g, stays within epsilon (T the detection tick's
travel time with the admitted delay and lag), its travel time from a 65 mm gap to the slow gap,
and the strain the same contact would reach on an object of the smallest declared D held off
the fixed pad (an obstacle), which the plan cannot see coming.

Run: .venv/bin/python benchmarks/bench_approach.py [--closes=2000] [--v_approach_mm_s=40]
     .venv/bin/python benchmarks/bench_approach.py --size_plan
     .venv/bin/python benchmarks/bench_approach.py --epsilon_pct 1.4 1.6 2.0 3.0 \
         --plot=docs/figures/approach_speedup.png
     .venv/bin/python benchmarks/bench_approach.py --impacts [--closes=40]
"""

import argparse
import collections
import dataclasses
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).parent))

from machine import describe  # noqa: E402

from lerobot_dsgrasp.control import ControllerConfig  # noqa: E402
from lerobot_dsgrasp.gripper.config import hardware_control_defaults  # noqa: E402
from lerobot_dsgrasp.sim.plant import HookeanPlant  # noqa: E402

D_M, FREE_M, K = 0.035, 0.030, 2000.0


def closes(
    cfg: ControllerConfig, n: int, label: str, d_m: float = D_M
) -> tuple[np.ndarray, float, int]:
    """(commit times in s, largest true strain, closes that never committed) on an object of
    side `d_m` from FREE_M of free travel."""
    ctrl = cfg.build()
    dt = cfg.control_period_s
    times, peak, missed = [], 0.0, 0
    for seed in tqdm(range(n), desc=label, leave=False):
        ctrl.reset()
        plant = HookeanPlant(
            k=K, diameter_m=d_m, alpha=cfg.alpha, sigma=cfg.detector.noise_sigma,
            gap0_m=d_m + FREE_M, control_period_s=dt, seed=seed,
        )  # fmt: skip
        for _ in range(cfg.timeout_ticks):
            gap, effort = plant.read()
            plant.advance(ctrl.step(gap, effort))
            peak = max(peak, plant.true_strain)
            if ctrl.state.committed:
                break
        if ctrl.state.committed:
            times.append(ctrl.state.commit_tick * dt)
        else:
            missed += 1
    return np.array(times), peak, missed


# (what, object D, clearance from the fixed pad): met during the fast part from a 65 mm gap
CONTACTS = [("larger", d, 0.0) for d in (0.040, 0.048, 0.058)] + [
    ("obstacle", D_M, c) for c in (0.004, 0.012, 0.022)
]


def impact(cfg: ControllerConfig, d: float, clearance: float, k: float, delay: int, seed: int):
    """(largest true strain, fault code) of one close on an object the fast part meets."""
    ctrl = cfg.build()
    plant = HookeanPlant(
        k=k, diameter_m=d, alpha=cfg.alpha, sigma=cfg.detector.noise_sigma, gap0_m=D_M + FREE_M,
        seed=seed, clearance_m=clearance, push_force_n=float("inf"),
    )  # fmt: skip
    late: collections.deque = collections.deque()
    peak = 0.0
    for _ in range(cfg.timeout_ticks):
        late.append(plant.read())
        gap, effort = late.popleft() if len(late) > delay else late[0]
        plant.advance(ctrl.step(gap, effort))
        peak = max(peak, plant.true_strain)
        s = ctrl.state
        if s.aborted or (s.committed and s.tick > s.commit_tick + 50):
            break
    return peak, ctrl.state.fault_code.name


def impacts(v: float, n: int) -> None:
    for eps in (1.4, 3.0):
        base = ControllerConfig(
            epsilon_pct=eps, diameter_mm=D_M * 1e3, timeout_ticks=3000, v_approach_mm_s=v
        )
        for cap in (False, True):
            cfg = dataclasses.replace(base, approach_impact_cap=cap)
            top = cfg.build().approach.top_speed(cfg.epsilon) * 1e3
            print(f"epsilon {eps:g} %, impact cap {cap}: free-space speed {max(top, 4):.3g} mm/s")
            for delay in (0, 1):
                for what, d, c in CONTACTS:
                    for k in (2000.0, 6000.0):
                        runs = [impact(cfg, d, c, k, delay, seed) for seed in range(n)]
                        peaks = np.array([r[0] for r in runs]) * 100
                        codes = collections.Counter(r[1] for r in runs)
                        print(
                            f"  delay {delay}  {what:<8} D {d * 1e3:2.0f} mm  clearance "
                            f"{c * 1e3:2.0f} mm  k {k:4.0f}: largest {peaks.max():5.2f} %  "
                            f"above eps {int(np.sum(peaks > eps))}/{n}  {dict(codes)}"
                        )


def size_plan(v: float, epsilons: list[float]) -> None:
    """The travel to the slow gap under v(g) = (eps g - c_hit) / T, against v_close and v_top."""
    for eps in epsilons:
        plan = ControllerConfig(diameter_mm=D_M * 1e3, epsilon_pct=eps, v_approach_mm_s=v)
        ap = plan.build().approach
        dt = ap.control_period_s
        travel_s = ap.travel_scale * dt  # the detection tick's travel time, delay and lag in
        g, t, top = D_M + FREE_M, 0.0, 0.0
        while g > ap.slow_gap_m:
            speed = min(ap.v_fast, max(ap.v_close, (eps / 100 * g - ap.hit_m) / travel_s))
            top = max(top, speed)
            g -= speed * dt
            t += dt
        print(
            f"epsilon {eps:g} %: c_hit {ap.hit_m * 1e3:.3f} mm, T {travel_s * 1e3:.0f} ms; "
            f"v_top {ap.top_speed(eps / 100) * 1e3:.1f} mm/s; v(g) from {(D_M + FREE_M) * 1e3:g} "
            f"to {ap.slow_gap_m * 1e3:.2f} mm in {t:.2f} s (v_close: "
            f"{(D_M + FREE_M - ap.slow_gap_m) / ap.v_close:.2f} s), at up to {top * 1e3:.1f} mm/s; "
            f"that speed on a {D_M * 1e3:g} mm object held off the fixed pad: "
            f"{(ap.hit_m + top * travel_s) / D_M * 100:.2f} %"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--closes", type=int, default=2000)
    ap.add_argument("--v_approach_mm_s", type=float, default=40.0)
    ap.add_argument("--epsilon_pct", type=float, nargs="+", default=[1.4, 1.6, 2.0, 3.0])
    ap.add_argument("--plot", default="", help="a PNG of the times and speed-ups against eps")
    ap.add_argument("--impacts", action="store_true")
    ap.add_argument("--size_plan", action="store_true")
    args = ap.parse_args()
    print(f"machine: {describe()}")
    if args.size_plan:
        size_plan(args.v_approach_mm_s, args.epsilon_pct)
        return
    if args.impacts:
        impacts(args.v_approach_mm_s, args.closes)
        return
    print(
        f"{args.closes} closes from {FREE_M * 1e3:g} mm of free travel, k = {K:g} N/m, "
        f"D = {D_M * 1e3:g} mm, the paper's noise (simulated seconds to commit)"
    )
    v = args.v_approach_mm_s
    figure = []  # (label, epsilon %, capped top speed, default / capped / uncapped times)
    for eps in args.epsilon_pct:
        base = ControllerConfig(epsilon_pct=eps, diameter_mm=D_M * 1e3, timeout_ticks=5000)
        top = dataclasses.replace(base, v_approach_mm_s=v).build().approach.top_speed(eps / 100)
        print(f"epsilon {eps:g} %: the impact cap allows {top * 1e3:.3g} mm/s (v_close {4:g})")
        figure.append((f"{eps:g} %", eps, top, compare(base, v, args.closes, D_M)))
    robot = dataclasses.replace(hardware_control_defaults(), timeout_ticks=5000)
    d_robot = robot.diameter_mm * 1e-3
    top = dataclasses.replace(robot, v_approach_mm_s=v).build().approach.top_speed(robot.epsilon)
    print(
        f"the robot's defaults (hardware_control_defaults: epsilon {robot.epsilon_pct:g} %, "
        f"D {robot.diameter_mm:g} +- {robot.diameter_tolerance_mm:g} mm, on a {d_robot * 1e3:g} mm "
        f"object): the impact cap allows {top * 1e3:.3g} mm/s"
    )
    figure.append(("robot", robot.epsilon_pct, top, compare(robot, v, args.closes, d_robot)))
    if args.plot:
        plot(figure, v, args.plot)


def compare(base: ControllerConfig, v: float, n: int, d_m: float) -> list[np.ndarray]:
    """Commit times of the default close, the capped and the uncapped fast approach."""
    capped = dataclasses.replace(base, v_approach_mm_s=v)
    rows = {
        "v_close all the way (default)": base,
        f"fast {v:g} mm/s, impact cap": capped,
        f"fast {v:g} mm/s, no cap": dataclasses.replace(capped, approach_impact_cap=False),
    }
    out = []
    for name, cfg in rows.items():
        t, peak, missed = closes(cfg, n, f"{base.epsilon_pct:g} % {name}", d_m)
        print(
            f"  {name:<30} median {np.median(t):5.2f} s  95th pct "
            f"{np.percentile(t, 95):5.2f} s  max {t.max():5.2f} s  uncommitted {missed}  "
            f"largest strain {peak * 100:.3f} %"
        )
        out.append(t)
    return out


def plot(figure: list, v: float, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sweep = [row for row in figure if row[0] != "robot"]
    robot = next(row for row in figure if row[0] == "robot")
    eps = np.array([row[1] for row in sweep])
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4))
    names = (
        "default close (v_close)",
        f"fast {v:g} mm/s, impact cap",
        "no cap (a contact met fast can pass eps)",
    )
    styles = (("k", "-o"), ("C0", "-o"), ("C3", "--o"))
    for i, (name, (color, style)) in enumerate(zip(names, styles, strict=True)):
        med = [np.median(row[3][i]) for row in sweep]
        p95 = [np.percentile(row[3][i], 95) for row in sweep]
        ax.plot(eps, med, style, color=color, label=f"{name}: median")
        ax.fill_between(eps, med, p95, color=color, alpha=0.12)
    ax.axhline(2.0, color="grey", lw=0.8, ls=":")
    ax.axhline(3.0, color="grey", lw=0.8, ls=":")
    ax.set_xlabel("epsilon (%)")
    ax.set_ylabel("commit time from 30 mm of free travel (s)\nmedian; band to the 95th pct")
    ax.set_title("k 2000 N/m, D 35 mm, the paper's noise")
    ax.legend(fontsize=7)
    speedup = [np.median(row[3][0]) / np.median(row[3][1]) for row in sweep]
    bx.plot(eps, speedup, "C0-o", label="impact cap, D 35 mm, the paper's noise")
    r = np.median(robot[3][0]) / np.median(robot[3][1])
    bx.plot([robot[1]], [r], "C2s", ms=8, label="the robot's defaults (D 40 +- 1 mm, its sensor)")
    for e, s_, row in zip(eps, speedup, sweep, strict=True):
        bx.annotate(f"v_top {row[2] * 1e3:.1f} mm/s", (e, s_), fontsize=7, xytext=(4, -10),
                    textcoords="offset points")  # fmt: skip
    bx.axhline(1.0, color="grey", lw=0.8)
    bx.set_xlabel("epsilon (%)")
    bx.set_ylabel("speed-up of the median commit (default / capped)")
    bx.legend(fontsize=7)
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"figure: {path}")


if __name__ == "__main__":
    main()
