"""A position-mode servo (an STS3215-like gripper drive) closing on a Hookean object.

The analytic plant (sim/plant.py) moves the jaw exactly as commanded; a real gripper servo
does not. Here the controller's goal is written on the bus's raw grid, rounded toward open
(as the robots do), and the servo's own loop, run at `substeps` per control tick, applies a
duty proportional to its position error in raw ticks (Feetech: duty = P x error / 4 in 0.1 %
units; LeRobot's P = 16 gives 4 units per tick), clipped at its torque limit. The jaw is
driven by that duty against the object, the drive's Coulomb friction (static friction
`stiction` times the kinetic one: it sticks until the duty beats it) and the motor's
back-EMF, a viscous drag that makes the loop a first-order lag (time constant damping /
stiffness). The encoder is read in whole raw ticks, and the jaw map's slope may be off: a
raw tick is `slope_error` more true travel than the controller's metres say.

The effort reading is the servo's duty (Feetech Present_Load) at the end of the tick, plus
Gaussian noise, in whole units, on top of the level at rest. While the jaw closes free the
duty carries the friction (the drive offset the calibration measures); pressing the object
it carries the object's force too, and so does the position error.

Numbers (defaults): bam's identified STS3215 (7.4 V: kt 1.18 N m/A, R 2.72 ohm) and the
Menagerie jaw lever (73.8 mm/rad) give a stall force of 43 N at the pad and a back-EMF drag
of about 100 N s/m there; the paper's 25 units per 0.75 N is alpha.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class ServoPlant:
    k: float  # object stiffness, N/m
    diameter_m: float
    alpha: float = 25.0 / 0.75  # load units per newton at the pad
    gain_per_tick: float = 4.0  # duty units per raw tick of position error (P = 16)
    tick_m: float = 0.11e-3  # one raw tick at the jaw, as the jaw map says
    slope_error: float = 0.0  # a raw tick is this much more true travel than the map says
    damping_n_s_per_m: float = 40.0  # back-EMF and viscous drag at the pad
    friction_n: float = 10.0 / (25.0 / 0.75)  # kinetic friction of the drive at the pad
    stiction: float = 1.3  # static / kinetic friction
    duty_limit: float = 500.0  # Max_Torque_Limit, 0.1 % units
    rest_level: float = 30.0  # the reading at rest
    sigma: float = 4.0
    quantum: float = 1.0
    substeps: int = 20
    control_period_s: float = 0.02
    gap0_m: float | None = None
    seed: int = 0
    x: float = field(init=False)  # true gap, m
    rng: np.random.Generator = field(init=False, repr=False)
    duty: float = field(init=False, default=0.0)  # the servo's duty at the last substep

    def __post_init__(self) -> None:
        self.x = self.diameter_m + 2e-3 if self.gap0_m is None else self.gap0_m
        self.rng = np.random.default_rng(self.seed)
        self._true_tick = self.tick_m * (1.0 + self.slope_error)
        self._goal_raw = self._enc()  # the servo starts at rest on its goal
        self._goal_m = self.gap_reading()  # the controller's goal, in its metres
        self._moving = False

    def _enc(self) -> int:
        return round(self.x / self._true_tick)

    def gap_reading(self) -> float:
        return self._enc() * self.tick_m

    @property
    def compression_m(self) -> float:
        return max(0.0, self.diameter_m - self.x)

    @property
    def force(self) -> float:
        return self.k * self.compression_m

    @property
    def true_strain(self) -> float:
        return self.compression_m / self.diameter_m

    def read(self) -> tuple[float, float]:
        noise = self.rng.normal(0.0, self.sigma) if self.sigma > 0 else 0.0
        effort = self.rest_level + self.duty + noise
        if self.quantum > 0:
            effort = self.quantum * round(effort / self.quantum)
        return self.gap_reading(), effort

    def advance(self, closing_velocity: float) -> None:
        """The controller's command: its goal moves, the bus gets it rounded toward open."""
        self._goal_m -= closing_velocity * self.control_period_s
        self._goal_raw = math.ceil(self._goal_m / self.tick_m - 1e-9)
        h = self.control_period_s / self.substeps
        f_k = self.friction_n
        for _ in range(self.substeps):
            err = self._enc() - self._goal_raw  # > 0: the goal is more closed than the jaw
            duty = max(-self.duty_limit, min(self.duty_limit, self.gain_per_tick * err))
            self.duty = duty
            drive = duty / self.alpha - self.force  # closing force on the jaw, N
            if not self._moving and abs(drive) <= self.stiction * f_k:
                continue
            v = math.copysign(max(0.0, abs(drive) - f_k), drive) / self.damping_n_s_per_m
            self._moving = v != 0.0
            self.x -= v * h
