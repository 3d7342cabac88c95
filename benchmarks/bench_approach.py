"""Closing time from a wide-open jaw (issue 22; docs/method.md section 5): from 30 mm of free
travel at the binding corner (k = 2000 N/m, D = 35 mm, the paper's noise, epsilon 1.4 %) on the
analytic plant, the simulated time from the close's first tick to its commit, with the
default approach (v_close all the way) and the fast free-space approach. Targets for the fast
one: median <= 2.0 s, 95th percentile <= 3.0 s, every close committed, none above epsilon.

Run: .venv/bin/python benchmarks/bench_approach.py [--closes=2000] [--v_approach_mm_s=40]
"""

import argparse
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--closes", type=int, default=2000)
    ap.add_argument("--v_approach_mm_s", type=float, default=40.0)
    args = ap.parse_args()
    print(f"machine: {describe()}")
    base = ControllerConfig(epsilon_pct=1.4, diameter_mm=D_M * 1e3, timeout_ticks=5000)
    rows = {
        "v_close all the way (default)": base,
        f"fast approach, {args.v_approach_mm_s:g} mm/s": dataclasses.replace(
            base, v_approach_mm_s=args.v_approach_mm_s
        ),
    }
    print(
        f"{args.closes} closes from {FREE_M * 1e3:g} mm of free travel, k = {K:g} N/m, "
        f"D = {D_M * 1e3:g} mm, epsilon 1.4 %, the paper's noise (simulated seconds to commit)"
    )
    for name, cfg in rows.items():
        t, peak, missed = closes(cfg, args.closes, name)
        print(
            f"  {name:<32} median {np.median(t):5.2f} s  95th pct {np.percentile(t, 95):5.2f} s"
            f"  max {t.max():5.2f} s  uncommitted {missed}  largest strain {peak * 100:.3f} %"
        )


if __name__ == "__main__":
    main()
