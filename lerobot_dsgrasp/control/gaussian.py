"""The normal tail the certificate needs, in numpy (no scipy in the control core)."""

from __future__ import annotations

import functools
import math

import numpy as np


def normal_sf(x: np.ndarray | float) -> np.ndarray:
    """P(N(0,1) > x), with small relative error far into the tail (numpy has no erfc).

    Chebyshev fit of erfc (Numerical Recipes `erfcc`), fractional error below 1.2e-7
    everywhere, which keeps tail probabilities of 1e-6 accurate to a part in a million.
    """
    x = np.asarray(x, dtype=float)
    z = np.abs(x) / math.sqrt(2.0)
    t = 1.0 / (1.0 + 0.5 * z)
    poly = (
        -z * z
        - 1.26551223
        + t
        * (
            1.00002368
            + t
            * (
                0.37409196
                + t
                * (
                    0.09678418
                    + t
                    * (
                        -0.18628806
                        + t
                        * (
                            0.27886807
                            + t
                            * (-1.13520398 + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))
                        )
                    )
                )
            )
        )
    )
    erfc = t * np.exp(poly)
    return np.where(x >= 0.0, 0.5 * erfc, 1.0 - 0.5 * erfc)


@functools.lru_cache(maxsize=1024)  # a pure function of p; every controller build asks for a few
def normal_isf(p: float) -> float:
    """z with P(N(0,1) > z) = p, by bisection on normal_sf (called once per config)."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"risk={p!r} is invalid: expected a probability in (0, 1)")
    lo, hi = -40.0, 40.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if float(normal_sf(mid)) > p:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def chi_ratio_isf(nu: int, p: float) -> float:
    """sqrt(chi2_nu quantile / nu) exceeded with probability p: the largest sample standard
    deviation, in sigmas, that nu degrees of freedom of Gaussian noise reach at p
    (Wilson-Hilferty's approximation)."""
    h = 2.0 / (9.0 * nu)
    chi2 = nu * (1.0 - h + normal_isf(p) * math.sqrt(h)) ** 3
    return math.sqrt(chi2 / nu)
