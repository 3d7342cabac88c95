"""Cost of one controller tick in CPython (target: < 20 us; a 50 Hz tick has 20 ms).

Run: .venv/bin/python benchmarks/bench_controller.py
"""

import dataclasses
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from machine import describe  # noqa: E402

from lerobot_dsgrasp.control import ControllerConfig  # noqa: E402
from lerobot_dsgrasp.sim.plant import HookeanPlant  # noqa: E402

TICKS = 200_000


def bench(cfg: ControllerConfig) -> tuple[float, float]:
    """Median and p99 of the controller step alone, microseconds, over whole closed-loop
    closes and holds on the analytic plant (the plant's own cost is outside the timing)."""
    cfg = dataclasses.replace(cfg, epsilon_pct=1.5, timeout_ticks=10**6)
    ctrl = cfg.build()
    samples = []
    perf = time.perf_counter_ns
    close_len, seed = 300, 0
    plant = None
    for i in range(TICKS):
        if i % close_len == 0:
            ctrl.reset()
            seed += 1
            plant = HookeanPlant(k=4000.0, diameter_m=0.04, alpha=0.025, sigma=0.003, seed=seed)
        gap, effort = plant.read()
        t0 = perf()
        v = ctrl.step(gap, effort)
        samples.append(perf() - t0)
        plant.advance(v)
    samples.sort()
    return statistics.median(samples) / 1e3, samples[int(0.99 * len(samples))] / 1e3


def main() -> None:
    print(f"machine: {describe()}")
    print(f"controller step, {TICKS} ticks each (budget of a 50 Hz tick: 20000 us; target < 20 us)")
    rows = {
        "strain, budget law (default)": ControllerConfig(),
        "strain, paper's law": ControllerConfig.paper_law(),
        "fixed_low": ControllerConfig(method="fixed_low"),
        "fixed_high": ControllerConfig(method="fixed_high"),
    }
    for name, cfg in rows.items():
        median, p99 = bench(cfg)
        print(f"  {name:<30} median {median:5.2f} us   p99 {p99:5.2f} us")


if __name__ == "__main__":
    main()
