"""Motion timing shared by the simulated lift and the scripted teleoperator (pure numpy)."""

from __future__ import annotations


def min_jerk(tau):
    """Minimum-jerk progress s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 for tau in [0, 1].

    Zero velocity and acceleration at both ends, so a grasped cube is never jerked; works on
    floats and numpy arrays.
    """
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
