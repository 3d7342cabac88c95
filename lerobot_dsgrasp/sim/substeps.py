"""One control tick of physics: `substeps` mj_steps with the actuator goals interpolated
linearly from the last tick's goal to this tick's, as the servo's trajectory generator does
(sim/scene.py says why).

This is the innermost loop of every sweep: the Python per substep is most of the sweep's
overhead over the physics. A tick usually moves one goal (the gripper's while it closes) or
none, so the ctrl row is written whole once, at the first substep, and after that only the
entries whose goal moves, straight into mjData's ctrl buffer as Python floats (a memoryview
item store, a few percent of a numpy setitem's cost). The arithmetic is the one numpy did
elementwise before, prev + fraction * (goal - prev) with the same two roundings, so the ctrl
values are the same to the bit; an entry whose goal stands still is prev + fraction * 0.0 at
every substep, the value written at the first.
"""

from __future__ import annotations

import mujoco
import numpy as np


class Substepper:
    """Steps one (model, data) pair; `act` maps the goal vector onto actuator indices."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, act: np.ndarray, n: int):
        self.model, self.data, self.n = model, data, n
        self._act = [int(a) for a in act]
        # the same floats numpy's (arange(1, n + 1) / n) gave the rows before
        self._fractions = (np.arange(1, n + 1) / n).tolist()
        # The data's ctrl buffer is allocated with the MjData and never moves, so one view
        # of it serves every tick.
        self._ctrl = memoryview(data.ctrl)

    def tick(self, prev: list[float], goal: list[float]) -> None:
        """Step from goal `prev` to `goal` (Python floats, the goal vector's order)."""
        # looked up per tick, not bound at import: a benchmark times mj_step by replacing it
        step = mujoco.mj_step
        m, d, ctrl, act = self.model, self.data, self._ctrl, self._act
        if goal == prev:  # a finite g - p is zero exactly when g == p
            for a, g in zip(act, goal, strict=True):
                ctrl[a] = g
            step(m, d, self.n)
            return
        moving = [(a, p, g - p) for a, p, g in zip(act, prev, goal, strict=True) if g != p]
        first, *rest = self._fractions
        for a, p, g in zip(act, prev, goal, strict=True):
            ctrl[a] = p + first * (g - p)
        step(m, d)
        for f in rest:
            for a, p, delta in moving:
                ctrl[a] = p + f * delta
            step(m, d)
