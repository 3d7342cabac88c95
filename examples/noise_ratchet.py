"""How effort noise ratchets a close-or-hold grasp above epsilon on the softest object, and
what the optional noise margin (noise_margin_sigma) buys back.

Run: .venv/bin/python examples/noise_ratchet.py
Analytic plant, k = k_min = 2000 N/m, D = 40 mm, eps = 1.5 %, sigma = 0.003 A (sigma_r = 0.15 %),
200 seeds per row: the true strain at stop (median over hold ticks 10-20 after the commit) and
the peak true strain over a 10 s hold.
"""

import numpy as np

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.sim.plant import HookeanPlant

SEEDS, LONG_HOLD, EPS = 200, 500, 0.015


def row(kp: float, margin: float, law: str = "paper") -> str:
    at_stop, peak = [], []
    for seed in range(SEEDS):
        if law == "paper":
            cfg = ControllerConfig.paper_law(
                epsilon_pct=EPS * 100, kp_mm_s_per_pct=kp, noise_margin_sigma=margin
            )
        else:  # the certified default (budget law, its own close)
            cfg = ControllerConfig(epsilon_pct=EPS * 100, kp_mm_s_per_pct=kp)
        ctrl = cfg.build()
        plant = HookeanPlant(k=2000, diameter_m=0.04, alpha=0.025, sigma=0.003, seed=seed)
        strains, s = [], ctrl.state
        while s.commit_tick is None or s.tick < s.commit_tick + LONG_HOLD:
            gap, effort = plant.read()
            plant.advance(ctrl.step(gap, effort))
            strains.append(plant.true_strain)
            if s.commit_tick is not None and s.tick == s.commit_tick + 20:
                at_stop.append(np.median(strains[-10:]))
        peak.append(max(strains))
    a, p = np.array(at_stop) * 100, np.array(peak) * 100
    over_a, over_p = np.mean(a > EPS * 100), np.mean(p > EPS * 100)
    return (
        f"| {law} | {kp:g} | {margin:g} | {a.mean():.3f} % | {a.max():.3f} % | {over_a:.0%} "
        f"| {p.mean():.3f} % | {p.max():.3f} % | {over_p:.0%} |"
    )


print(
    "| hold law | kp (mm/s per %) | noise_margin_sigma | at stop, mean | at stop, max "
    "| at stop > eps | 10 s hold peak, mean | max | peak > eps |"
)
print("|---|---|---|---|---|---|---|---|---|")
for kp, margin in ((1, 0), (2, 0), (5, 0), (10, 0), (2, 2), (2, 3), (2, 4)):
    print(row(kp, margin))
for kp in (2, 10):
    print(row(kp, 0, law="budget"))
