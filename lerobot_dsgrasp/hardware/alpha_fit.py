"""The statistics of dsgrasp-calibrate-alpha: a line through load against gap, and alpha's
lower confidence bound (docs/hardware.md, step 3, derives it).

Per closing i, ordinary least squares with an intercept over the linear part of the squeeze
gives the slope s_i (effort units per mm of closing) and its standard error se_i. Over n
closings:

    s = mean(s_i)
    statistical margin m = max(z * sqrt(sum se_i^2) / n,  t_{n-1} * std(s_i) / sqrt(n))
    alpha_hat   = 1000 s / k_ref
    alpha_lower = 1000 (s - m) / (k_ref (1 + u_ref) (1 + e_jaw))

z and t_{n-1} are the one-sided normal and Student quantiles of the confidence; the first
term trusts each fit's white-noise error, the second the scatter between closings (which also
holds correlated noise and re-seating), and the larger one counts. u_ref bounds the
reference's relative stiffness error (k_true <= k_ref (1 + u_ref)); e_jaw bounds how much more
the jaw travels than its map says (control.jaw_slope_error), which makes the fitted slope per
mapped mm read up to (1 + e_jaw) high. Each of the three can only lower the bound.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lerobot_dsgrasp.control.gaussian import normal_isf


@dataclass(frozen=True)
class LineFit:
    slope: float  # dy/dx
    intercept: float
    se: float  # the slope's standard error (white residuals)
    resid_sigma: float
    n: int
    x_lo: float
    x_hi: float


def fit_line(x: np.ndarray, y: np.ndarray) -> LineFit:
    """Least squares y = a + b x with its standard error; needs 3 points and spread in x."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n = x.size
    xm, ym = x.mean(), y.mean()
    sxx = float(np.sum((x - xm) ** 2))
    if n < 3 or sxx <= 0.0:
        raise ValueError(f"a line needs 3 points spread in x (got {n}, spread {sxx:g})")
    b = float(np.sum((x - xm) * (y - ym)) / sxx)
    a = float(ym - b * xm)
    resid = y - (a + b * x)
    s = math.sqrt(float(np.sum(resid**2)) / (n - 2))
    return LineFit(b, a, s / math.sqrt(sxx), s, n, float(x.min()), float(x.max()))


def nonlinearity(x: np.ndarray, y: np.ndarray) -> float:
    """|slope of the second half - slope of the first half| / |slope of the whole| (halves of
    the x range): 0 for a line; a stiffening or yielding reference reads large."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    mid = 0.5 * (x.min() + x.max())
    lo, hi = x <= mid, x > mid
    whole = fit_line(x, y).slope
    return abs(fit_line(x[hi], y[hi]).slope - fit_line(x[lo], y[lo]).slope) / abs(whole)


def student_t_isf(p: float, nu: int) -> float:
    """t with P(T_nu > t) = p, for an integer nu >= 1 (closed-form CDF, bisection)."""
    if not 0.0 < p < 0.5:
        raise ValueError(f"p={p!r} is invalid: expected a tail probability in (0, 0.5)")
    if nu < 1:
        raise ValueError(f"nu={nu!r} is invalid: expected >= 1 degrees of freedom")

    def tail(t: float) -> float:
        # Abramowitz & Stegun 26.7.3-4: A(t|nu) = P(|T| < t) as a finite trigonometric sum.
        th = math.atan(t / math.sqrt(nu))
        c2, s = math.cos(th) ** 2, math.sin(th)
        if nu % 2:
            term, acc = math.cos(th), math.cos(th) if nu > 1 else 0.0
            for k in range(3, nu - 1, 2):
                term *= c2 * (k - 1) / k
                acc += term
            a = 2.0 / math.pi * (th + s * acc)
        else:
            term, acc = 1.0, 1.0
            for k in range(2, nu - 1, 2):
                term *= c2 * (k - 1) / k
                acc += term
            a = s * acc
        return 0.5 * (1.0 - a)

    lo, hi = 0.0, 1.0
    while tail(hi) > p:
        hi *= 2.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if tail(mid) > p:
            lo = mid
        else:
            hi = mid
    return hi


@dataclass(frozen=True)
class AlphaBound:
    slope: float  # mean squeeze slope, effort units per mm of closing (> 0)
    se_within: float  # sqrt(sum se_i^2) / n
    se_between: float  # std(s_i) / sqrt(n)
    z: float
    t: float
    margin: float  # the statistical margin on the slope
    alpha_hat: float  # effort units per newton, the point estimate
    alpha_lower: float  # the conservative alpha
    k_ref: float
    rel_uncertainty: float
    jaw_slope_error: float
    confidence: float

    @property
    def ratio(self) -> float:
        """alpha_lower / alpha_hat: what the bound gives away."""
        return self.alpha_lower / self.alpha_hat

    @property
    def factors(self) -> dict[str, float]:
        """The bound as alpha_hat times three factors, each <= 1."""
        return {
            "statistical": 1.0 - self.margin / self.slope,
            "reference": 1.0 / (1.0 + self.rel_uncertainty),
            "jaw": 1.0 / (1.0 + self.jaw_slope_error),
        }


def alpha_bound(
    slopes: list[float],
    ses: list[float],
    *,
    k_ref: float,
    rel_uncertainty: float,
    jaw_slope_error: float,
    confidence: float,
) -> AlphaBound:
    """The lower bound of the module docstring from per-closing slopes (units per mm)."""
    s = np.asarray(slopes, dtype=float)
    n = s.size
    if n < 2:
        raise ValueError(f"n_closings={n} is invalid: expected at least 2 closings")
    mean = float(s.mean())
    se_w = math.sqrt(float(np.sum(np.square(ses)))) / n
    se_b = float(s.std(ddof=1)) / math.sqrt(n)
    p = 1.0 - confidence
    z, t = normal_isf(p), student_t_isf(p, n - 1)
    margin = max(z * se_w, t * se_b)
    alpha_hat = 1e3 * mean / k_ref
    lower = 1e3 * (mean - margin) / (k_ref * (1.0 + rel_uncertainty) * (1.0 + jaw_slope_error))
    return AlphaBound(
        mean, se_w, se_b, z, t, margin, alpha_hat, lower, k_ref, rel_uncertainty,
        jaw_slope_error, confidence,
    )  # fmt: skip
