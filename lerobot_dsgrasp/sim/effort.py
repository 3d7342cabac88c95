"""The modelled gripper effort signal I = I_idle + alpha * F + noise (paper section 4.1).

F is the normal force the moving pad presses into the object: the only load the gripper
motor carries (the fixed pad's reaction closes through the gripper body, not the motor).
Noise is Gaussian per control tick, drawn from the trial's own generator, so a seed fixes
the whole sequence.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EffortPreset:
    """One sensor model; all effort quantities are in the sensor's own units."""

    name: str
    units: str
    alpha: float  # effort units per newton of moving-pad force
    sigma: float  # free-closing noise, standard deviation
    threshold: float  # contact threshold dI_th handed to the detector
    idle: float  # I_idle, the free-closing level (removed again by the detector's baseline)
    f_th_effort: float  # fixed_high stop above contact
    quantum: float = 0.0  # resolution of the reading (0 = continuous)
    limit: float = float("inf")  # |reading| saturates here


PAPER = EffortPreset(
    name="paper",
    units="A",
    alpha=0.025,
    sigma=0.003,
    threshold=3.3 * 0.003,
    idle=0.05,
    f_th_effort=0.10,  # the paper's "aggressive (0.10 A)" baseline
)

# Feetech STS3215 Present_Load (0.1 % duty, integer, about +-1000): 25 units ~ 0.75 N at the
# jaw (paper 4.2), threshold 20 against a free-closing noise of +-3 to 5 units.
FEETECH = EffortPreset(
    name="feetech",
    units="load units",
    alpha=25.0 / 0.75,
    sigma=4.0,
    threshold=20.0,
    idle=30.0,
    f_th_effort=25.0,
    quantum=1.0,
    limit=1000.0,
)

PRESETS: dict[str, EffortPreset] = {p.name: p for p in (PAPER, FEETECH)}


def get_preset(name: str) -> EffortPreset:
    try:
        return PRESETS[name]
    except KeyError:
        raise ValueError(
            f"effort_preset={name!r} is invalid; accepted: {' | '.join(PRESETS)}"
        ) from None


class EffortModel:
    """Turns the true moving-pad force into the effort reading the controller sees."""

    def __init__(self, preset: EffortPreset, rng: np.random.Generator):
        self.preset = preset
        self.rng = rng

    def sample(self, force_n: float) -> float:
        p = self.preset
        value = p.idle + p.alpha * force_n + p.sigma * self.rng.standard_normal()
        if p.quantum > 0.0:
            value = p.quantum * round(value / p.quantum)
        return float(min(max(value, -p.limit), p.limit))
