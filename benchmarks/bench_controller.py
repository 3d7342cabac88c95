"""Cost of one controller tick in CPython (target: < 20 us; a 50 Hz tick has 20 ms).

Run: .venv/bin/python benchmarks/bench_controller.py
"""

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from machine import describe  # noqa: E402

from lerobot_dsgrasp.control import ControllerConfig  # noqa: E402
from lerobot_dsgrasp.sim.plant import HookeanPlant  # noqa: E402

TICKS = 200_000


def bench(method: str) -> tuple[float, float]:
    """Median and p99 of the controller step alone, microseconds, over whole closes."""
    cfg = ControllerConfig(method=method, epsilon_pct=1.5, timeout_ticks=10**9)
    ctrl = cfg.build()
    samples = []
    perf = time.perf_counter_ns
    # pre-generate samples of many closes so the plant's cost is outside the timed region
    plant = HookeanPlant(k=4000.0, diameter_m=0.04, alpha=0.025, sigma=0.003, seed=0)
    inputs, close_len = [], 300
    for t in range(close_len):
        gap, effort = plant.read()
        inputs.append((gap, effort))
        plant.advance(cfg.v_close_mm_s * 1e-3 if t < 25 else 0.0)
    for i in range(TICKS):
        if i % close_len == 0:
            ctrl.reset()
        gap, effort = inputs[i % close_len]
        t0 = perf()
        ctrl.step(gap, effort)
        samples.append(perf() - t0)
    samples.sort()
    return statistics.median(samples) / 1e3, samples[int(0.99 * len(samples))] / 1e3


def main() -> None:
    print(f"machine: {describe()}")
    print(f"controller step, {TICKS} ticks each (budget of a 50 Hz tick: 20000 us; target < 20 us)")
    for method in ("strain", "fixed_low", "fixed_high"):
        median, p99 = bench(method)
        print(f"  {method:<10} median {median:5.2f} us   p99 {p99:5.2f} us")


if __name__ == "__main__":
    main()
