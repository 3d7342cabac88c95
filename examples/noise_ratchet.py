"""How effort noise ratchets a close-or-hold grasp above epsilon on the softest object.

Run: .venv/bin/python examples/noise_ratchet.py
Analytic plant, k = k_min = 2000 N/m, D = 40 mm, eps = 1.5 %, sigma = 0.003 A (sigma_r = 0.15 %),
200 seeds per row: the true strain at stop (median over hold ticks 10-20 after the commit) and
after a 10 s hold, for a few gains kp.
"""

import numpy as np

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.hookean_plant import HookeanPlant

SEEDS, LONG_HOLD = 200, 500

print(f"{'kp mm/s/%':>10} {'stop mean %':>12} {'stop max %':>11} {'> eps':>6} {'10 s hold %':>12}")
for kp in (1.0, 2.0, 5.0, 10.0):
    at_stop, long = [], []
    for seed in range(SEEDS):
        ctrl = ControllerConfig(epsilon_pct=1.5, kp_mm_s_per_pct=kp).build()
        plant = HookeanPlant(k=2000, diameter_m=0.04, alpha=0.025, sigma=0.003, seed=seed)
        strains, s = [], ctrl.state
        while s.commit_tick is None or s.tick < s.commit_tick + LONG_HOLD:
            gap, effort = plant.read()
            plant.advance(ctrl.step(gap, effort))
            strains.append(plant.true_strain)
            if s.commit_tick is not None and s.tick == s.commit_tick + 20:
                at_stop.append(np.median(strains[-10:]))
        long.append(strains[-1])
    a = np.array(at_stop) * 100
    print(f"{kp:10.1f} {a.mean():12.3f} {a.max():11.3f} {np.mean(a > 1.5):6.0%} "
          f"{np.mean(long) * 100:12.3f}")
