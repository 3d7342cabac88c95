"""Cost of one certified floor, cold (the DP a config build runs once and caches per latch
model: control/certificate.py, and under AR(1) noise control/correlated.py).

Run: .venv/bin/python benchmarks/bench_floor.py
"""

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from machine import describe  # noqa: E402

from lerobot_dsgrasp.control import ControllerConfig  # noqa: E402
from lerobot_dsgrasp.control.admitted import AdmittedModel  # noqa: E402
from lerobot_dsgrasp.control.certificate import latch_quantile_m  # noqa: E402
from lerobot_dsgrasp.gripper.config import hardware_control_defaults  # noqa: E402

REPEATS = 3


def cold_floor_s(cfg: ControllerConfig) -> tuple[float, float]:
    """(best wall time of a cold floor over REPEATS, the floor in percent)."""
    best = float("inf")
    for _ in range(REPEATS):
        latch_quantile_m.cache_clear()
        t0 = time.perf_counter()
        floor = cfg.build().floor
        best = min(best, time.perf_counter() - t0)
    return best, floor * 100


def main() -> None:
    print(f"machine: {describe()}")
    corner = dict(diameter_mm=35.0, epsilon_pct=5.0)
    rows = {
        "corner, the paper's sensor (iid)": ControllerConfig(**corner),
        "corner, AdmittedModel.servo()": ControllerConfig(**corner, admitted=AdmittedModel.servo()),
        "corner, servo(), v_close 2 mm/s": ControllerConfig(
            **corner, admitted=AdmittedModel.servo(), v_close_mm_s=2.0
        ),
        "so101_dsgrasp defaults (servo)": hardware_control_defaults(),
    }
    print(f"certified floor, cold cache, best of {REPEATS} (a config build; cached after)")
    for name, cfg in rows.items():
        seconds, floor = cold_floor_s(cfg)
        print(f"  {name:<34} {seconds:6.2f} s   floor {floor:.3f} %")


if __name__ == "__main__":
    main()
