"""One control tick of physics: `substeps` mj_steps with the actuator goals interpolated
linearly from the last tick's goal to this tick's, as the servo's trajectory generator does
(sim/scene.py says why).

This is the innermost loop of every sweep: the Python per substep is most of the sweep's
overhead over the physics, so the rows of ctrl are computed once per tick into buffers owned
here, and copied into mjData as raw bytes (a memoryview slice assignment costs a tenth of a
numpy setitem). The arithmetic is the one numpy did before these buffers existed,
prev + fraction * (goal - prev) elementwise, so the ctrl values are the same to the bit.
"""

from __future__ import annotations

import mujoco
import numpy as np


class Substepper:
    """Steps one (model, data) pair; `act` maps the goal vector onto actuator indices."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, act: np.ndarray, n: int):
        self.model, self.data, self.n = model, data, n
        self._act = act
        self._identity = bool(np.array_equal(act, np.arange(model.nu)))
        self._fractions = (np.arange(1, n + 1) / n)[:, None]
        self._delta = np.empty(len(act))
        self._rows = np.empty((n, len(act)))
        # The data's ctrl buffer is allocated with the MjData and never moves, so one view
        # of its bytes serves every tick.
        self._ctrl_bytes = memoryview(data.ctrl).cast("B")
        self._row_bytes = [memoryview(row).cast("B") for row in self._rows]

    def tick(self, prev: np.ndarray, goal: np.ndarray, still: bool) -> None:
        """Step from goal `prev` to `goal`; `still`: they are equal (the caller compared)."""
        # looked up per tick, not bound at import: a benchmark times mj_step by replacing it
        step = mujoco.mj_step
        m, d = self.model, self.data
        if still:
            d.ctrl[self._act] = goal
            step(m, d, self.n)
            return
        rows = self._rows
        np.subtract(goal, prev, out=self._delta)
        np.multiply(self._fractions, self._delta, out=rows)
        np.add(prev, rows, out=rows)
        if self._identity:
            ctrl = self._ctrl_bytes
            for row in self._row_bytes:
                ctrl[:] = row
                step(m, d)
        else:
            ctrl, act = d.ctrl, self._act
            for row in rows:
                ctrl[act] = row
                step(m, d)
