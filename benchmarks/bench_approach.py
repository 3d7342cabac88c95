"""Closing time from a wide-open jaw (issue 22; docs/method.md section 5): from 30 mm of free
travel at the binding corner (k = 2000 N/m, D = 35 mm, the paper's noise) on the analytic
plant, the simulated time from the close's first tick to its commit, with the default approach
(v_close all the way) and the fast free-space approach with and without its impact cap, at
epsilon 1.4 % (the corner's floor) and above. Targets at 1.4 %: median <= 2.0 s, 95th
percentile <= 3.0 s, every close committed, none above epsilon.

With --impacts it prints instead the largest true strain of contacts met during the fast part
(an object larger than declared resting on the fixed pad, the declared one held off it by an
obstacle, at k = 2000 and 6000 N/m, the reading on time or a tick late), capped and not.

Run: .venv/bin/python benchmarks/bench_approach.py [--closes=2000] [--v_approach_mm_s=40]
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
from lerobot_dsgrasp.sim.plant import HookeanPlant  # noqa: E402

D_M, FREE_M, K = 0.035, 0.030, 2000.0


def closes(cfg: ControllerConfig, n: int, label: str) -> tuple[np.ndarray, float, int]:
    """(commit times in s, largest true strain, closes that never committed)."""
    ctrl = cfg.build()
    dt = cfg.control_period_s
    times, peak, missed = [], 0.0, 0
    for seed in tqdm(range(n), desc=label, leave=False):
        ctrl.reset()
        plant = HookeanPlant(
            k=K, diameter_m=D_M, alpha=cfg.alpha, sigma=cfg.detector.noise_sigma,
            gap0_m=D_M + FREE_M, control_period_s=dt, seed=seed,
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--closes", type=int, default=2000)
    ap.add_argument("--v_approach_mm_s", type=float, default=40.0)
    ap.add_argument("--epsilon_pct", type=float, nargs="+", default=[1.4, 2.0, 3.0])
    ap.add_argument("--impacts", action="store_true")
    args = ap.parse_args()
    print(f"machine: {describe()}")
    if args.impacts:
        impacts(args.v_approach_mm_s, args.closes)
        return
    print(
        f"{args.closes} closes from {FREE_M * 1e3:g} mm of free travel, k = {K:g} N/m, "
        f"D = {D_M * 1e3:g} mm, the paper's noise (simulated seconds to commit)"
    )
    v = args.v_approach_mm_s
    for eps in args.epsilon_pct:
        base = ControllerConfig(epsilon_pct=eps, diameter_mm=D_M * 1e3, timeout_ticks=5000)
        capped = dataclasses.replace(base, v_approach_mm_s=v)
        rows = {
            "v_close all the way (default)": base,
            f"fast {v:g} mm/s, impact cap": capped,
            f"fast {v:g} mm/s, no cap": dataclasses.replace(capped, approach_impact_cap=False),
        }
        top = capped.build().approach.top_speed(base.epsilon) * 1e3
        print(f"epsilon {eps:g} %: the impact cap allows {top:.3g} mm/s (v_close {4:g})")
        for name, cfg in rows.items():
            t, peak, missed = closes(cfg, args.closes, f"{eps:g} % {name}")
            print(
                f"  {name:<30} median {np.median(t):5.2f} s  95th pct "
                f"{np.percentile(t, 95):5.2f} s  max {t.max():5.2f} s  uncommitted {missed}  "
                f"largest strain {peak * 100:.3f} %"
            )


if __name__ == "__main__":
    main()
