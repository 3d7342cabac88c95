"""The modelled gripper effort signal (paper section 4.1, and a Feetech-like reading).

    I = I_idle + alpha * F + noise                                   (paper preset, amperes)
      + motion offset + gain * (gravity torque - its value at the grasp pose)   (feetech)
    then rounded to the reading's resolution and clipped to its range.

F is the normal force the moving pad presses into the object: the only load the gripper
motor carries (the fixed pad's reaction closes through the gripper body, not the motor).
Noise is Gaussian per control tick, drawn from the trial's own generator, so a seed fixes
the whole sequence; the deterministic terms are added after the draw, so a preset without
them gives exactly the reading it gave before they existed.

The Feetech STS3215 terms (DESIGN.md section 7):
- integer load units (0.1 % duty), clipped at +-1000; noise sigma 4 units (the paper's
  +-3 to 5 units of free-closing noise);
- a friction offset while the servo is driven: about +14 units while the jaw closes and -18
  while it opens (public SO-ARM100 logs, issue 26), relative to the reading at rest: full as
  soon as the drive moves (Coulomb friction), in the direction the goal last moved, for as long
  as the goal moved within the last `motion_hold_s` (40 ms); gone once the goal has held that
  long. On the simulated robot the goal that counts is the one the controller requested, before
  the bus truncated it to a raw tick: the drive is read as driven for as long as the close is
  commanded, at every speed (the logs' +14 is a stepped close). Whether a real STS3215 instead
  reads its friction only on the ticks where a slow, truncated goal steps (0.2 mm/s: one step
  in 29 ticks) is not known from the logs; dsgrasp-calibrate-noise at the slow window's speed
  would show it as a smaller offset and more noise, which the certificate then uses;
- the gripper's bias torque: the torque the servo spends holding the moving jaw against
  gravity and the arm's motion (MuJoCo's qfrc_bias on the gripper joint), relative to its
  value at the grasp pose, in load units through the same calibration as the force
  (`load_per_nm` = alpha / jaw lever), so it changes as the wrist turns during a lift or a
  shake.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

# d gap / d q of the Menagerie jaw at the parallel opening (sim/kinematics.py): a newton at the
# pad is this many newton-metres at the gripper joint.
JAW_LEVER_M = 0.0738
# Noise draws taken from the generator at a time (a paper trial reads about 180).
_NORMAL_BLOCK = 64


@dataclass(frozen=True)
class EffortPreset:
    """One sensor model; all effort quantities are in the sensor's own units."""

    name: str
    units: str
    alpha: float  # effort units per newton of moving-pad force
    sigma: float  # free-closing noise, standard deviation
    threshold: float  # contact threshold dI_th handed to the detector
    idle: float  # I_idle, the level at rest at the grasp pose
    f_th_effort: float  # fixed_high stop above contact
    quantum: float = 0.0  # resolution of the reading (0 = continuous)
    limit: float = float("inf")  # |reading| saturates here
    closing_offset: float = 0.0  # added while the drive closes (its friction)
    opening_offset: float = 0.0  # added while the drive opens
    motion_hold_s: float = 0.04  # the drive counts as moving this long after the goal moved
    load_per_nm: float = 0.0  # effort units per N m of the gripper's bias torque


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
FEETECH_ALPHA = 25.0 / 0.75
FEETECH = EffortPreset(
    name="feetech",
    units="load units",
    alpha=FEETECH_ALPHA,
    sigma=4.0,
    threshold=20.0,
    idle=30.0,
    f_th_effort=25.0,
    quantum=1.0,
    limit=1000.0,
    closing_offset=14.0,
    opening_offset=-18.0,
    load_per_nm=FEETECH_ALPHA / JAW_LEVER_M,
)

PRESETS: dict[str, EffortPreset] = {p.name: p for p in (PAPER, FEETECH)}


def get_preset(name: str | EffortPreset, noise_scale: float = 1.0) -> EffortPreset:
    """The preset called `name` (a preset given is taken as is), its noise sigma times
    `noise_scale` (a noisier sensor than the preset's, as the robustness design draws)."""
    if isinstance(name, EffortPreset):
        preset = name
    else:
        try:
            preset = PRESETS[name]
        except KeyError:
            raise ValueError(
                f"effort_preset={name!r} is invalid; accepted: {' | '.join(PRESETS)}"
            ) from None
    if noise_scale != 1.0:
        preset = dataclasses.replace(preset, sigma=preset.sigma * noise_scale)
    return preset


class EffortModel:
    """Turns the true moving-pad force (and the drive's state) into the effort reading.

    One per trial (it remembers how recently the goal moved). It takes its noise from `rng`
    in blocks (`_standard_normal`), so the generator is its own: another draw from it would
    come after a whole block, not after this model's last reading."""

    def __init__(
        self, preset: EffortPreset, rng: np.random.Generator, control_period_s: float = 0.02
    ):
        self.preset = preset
        self.rng = rng
        self._normals: Iterator[float] = iter(())
        self._hold_ticks = max(1, round(preset.motion_hold_s / control_period_s))
        self._still_ticks = self._hold_ticks  # ticks since the goal last moved
        self._closing = True  # the direction it last moved

    def sample(
        self,
        force_n: float,
        closing_speed_m_s: float = 0.0,
        bias_torque_nm: float = 0.0,
    ) -> float:
        """One reading. `closing_speed_m_s`: the goal's jaw-gap speed over the last tick
        (positive closes); `bias_torque_nm`: the gripper's gravity-and-motion torque minus its
        value at the grasp pose (positive where it loads the jaw like a squeeze)."""
        p = self.preset
        value = p.idle + p.alpha * force_n + p.sigma * self._standard_normal()
        if p.closing_offset or p.opening_offset:
            value += self._motion_offset(closing_speed_m_s)
        if p.load_per_nm and math.isfinite(bias_torque_nm):
            value += p.load_per_nm * bias_torque_nm
        if p.quantum > 0.0:
            value = p.quantum * round(value / p.quantum)
        return float(min(max(value, -p.limit), p.limit))

    def _standard_normal(self) -> float:
        """The generator's next standard normal. Drawn in blocks: a block is the same sequence
        as one call per draw (numpy fills it with the same per-draw routine), at a tenth of
        the per-call cost, which each control tick would pay."""
        try:
            return next(self._normals)
        except StopIteration:
            self._normals = iter(self.rng.standard_normal(_NORMAL_BLOCK).tolist())
            return next(self._normals)

    def _motion_offset(self, closing_speed_m_s: float) -> float:
        if closing_speed_m_s != 0.0:
            self._still_ticks = 0
            self._closing = closing_speed_m_s > 0.0
        else:
            self._still_ticks += 1
        if self._still_ticks >= self._hold_ticks:
            return 0.0
        p = self.preset
        return p.closing_offset if self._closing else p.opening_offset
