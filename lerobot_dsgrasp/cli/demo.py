"""`dsgrasp-demo`: the controller closing on analytic Hookean objects (no robot, no simulator).

Closes the strain controller and the two fixed-force baselines on a soft, a medium and a
firm object under the paper's simulated effort noise, and prints where each stopped.
"""

from __future__ import annotations

import numpy as np

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.hookean_plant import HookeanPlant

HOLD_TICKS = 20


def close_and_hold(cfg: ControllerConfig, k: float, seed: int) -> tuple[float, float, int]:
    """Settled true strain, grip force and contact tick of one close."""
    ctrl = cfg.build()
    plant = HookeanPlant(k=k, diameter_m=0.040, alpha=cfg.alpha, sigma=0.003, seed=seed)
    strains, s = [], ctrl.state
    while not (s.committed and s.tick >= s.commit_tick + HOLD_TICKS) and not s.timed_out:
        gap, effort = plant.read()
        plant.advance(ctrl.step(gap, effort))
        strains.append(plant.true_strain)
    return float(np.median(strains[-10:])), plant.force, s.latch_tick


def main() -> None:
    methods = {
        "strain eps=1.5%": ControllerConfig(epsilon_pct=1.5),
        "fixed_low": ControllerConfig(method="fixed_low"),
        "fixed_high": ControllerConfig(method="fixed_high"),
    }
    print("Closing on a 40 mm Hookean object, effort noise 0.003 A, v_close 5 mm/s")
    print(f"{'method':<16} {'k (N/m)':>8} {'contact tick':>12} {'strain %':>9} {'force N':>8}")
    worst = 0.0
    for name, cfg in methods.items():
        for k in (2000.0, 4000.0, 10000.0):
            strain, force, tick = close_and_hold(cfg, k, seed=1)
            print(f"{name:<16} {k:8.0f} {tick:12d} {strain * 100:9.3f} {force:8.2f}")
            if cfg.method == "strain":
                worst = max(worst, strain)
    print(f"strain controller: worst settled strain {worst * 100:.2f} % against epsilon 1.5 %")


if __name__ == "__main__":
    main()
