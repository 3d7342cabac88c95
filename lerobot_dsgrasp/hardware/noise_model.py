"""What dsgrasp-calibrate-noise measures of the admitted model (control/admitted.py).

From the free closings it already records:

- the noise's lag-1 autocorrelation, pooled over the closings with each closing's own mean
  removed: its upper bound (3 standard errors, 1 / sqrt(n), above the estimate) is the AR(1)
  rho;
- the level's drift over the session: the largest distance of one rest group's baseline (per
  closing and per pose) from the session's rest level, in sigmas, less what a baseline's own
  noise explains, no lower than zero;
- the effort's delay behind the motion: the effort averaged over the closings, aligned at the
  first tick the gap moved, and the first tick whose mean is past half the free-closing
  offset (only where that offset is clear of the mean's noise; otherwise not determined);
- the reading's quantum and the number of samples behind sigma.

Each is written as measured (at its upper bound), so the floor and the budget cover what the
file says; a delay that could not be determined is not written, nor is the servo's lag (the
gap telemetry reads the jaw, not its goal in mm): those stay at the config's (the real
robot's default is AdmittedModel.servo(), gripper/config.py; the ideal sensor's elsewhere).
"""

from __future__ import annotations

import math

import numpy as np

Z_UPPER = 3.0  # standard errors above the estimate a measured correlation is written at


def ar1_upper(groups: list[np.ndarray]) -> tuple[float, float]:
    """(the pooled lag-1 autocorrelation, its upper bound) of the groups' samples."""
    num = den = 0.0
    n = 0
    for g in groups:
        if g.size < 3:
            continue
        x = g - g.mean()
        num += float(np.dot(x[1:], x[:-1]))
        den += float(np.dot(x, x))
        n += g.size - 1
    if den <= 0.0 or n == 0:
        return 0.0, 0.0
    rho = num / den
    return rho, rho + Z_UPPER / math.sqrt(n)


def session_drift_sigmas(rest_groups: list[float], rest_level: float, se: float, sigma: float):
    """The largest rest group's distance from the session's level, in sigmas, less Z_UPPER of
    one baseline's standard errors (what noise alone reaches), at least zero."""
    if not rest_groups or sigma <= 0.0:
        return 0.0
    spread = max(abs(c - rest_level) for c in rest_groups)
    return max(0.0, (spread - Z_UPPER * se) / sigma)


def effort_delay_ticks(onsets: list[np.ndarray], lead: int, offset: float, sigma: float):
    """Ticks the effort's free-closing offset shows after the gap first moved (the onsets are
    efforts from `lead` ticks before that tick on); None where the offset is not clear."""
    rows = [o for o in onsets if o.size > lead]
    if not rows:
        return None
    n = min(o.size for o in rows)
    mean = np.mean([o[:n] for o in rows], axis=0)
    rest = float(mean[:lead].mean()) if lead else float(mean[0])
    se = sigma / math.sqrt(len(rows))
    if abs(offset) < 2.0 * Z_UPPER * se:
        return None
    past = np.nonzero((mean[lead:] - rest) * math.copysign(1.0, offset) > 0.5 * abs(offset))[0]
    return int(past[0]) if past.size else None


def admitted_values(*, rho, rho_upper, drift_sigmas, delay_ticks, quantum, n_samples) -> dict:
    """The calibration file's control.admitted fields: what the arm showed, at its bounds."""
    return {
        "control.admitted.drift_sigmas": _up(drift_sigmas, 0.1),
        **({} if delay_ticks is None else {"control.admitted.delay_ticks": int(delay_ticks)}),
        # the correlation at its upper bound whether or not the closings show one: the
        # exact AR(1) tail (control/correlated.py) costs in proportion to rho, so a bound near
        # zero replaces the robot's default 0.5 and buys its floor back
        "control.admitted.ar1_rho": min(0.95, _up(max(rho_upper, 0.0), 0.05)),
        "control.admitted.quantum": float(quantum),
        # sigma's confidence bound needs a count (a result built without one leaves it exact)
        **({"control.admitted.sigma_samples": int(n_samples)} if n_samples >= 10 else {}),
    }


def _up(x: float, step: float) -> float:
    return round(math.ceil(x / step - 1e-9) * step, 4)
