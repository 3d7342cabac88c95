"""Force proxy, strain estimate and the certification arithmetic (paper 3.2-3.4)."""

from __future__ import annotations


def force_proxy(effort: float, i0: float, alpha: float) -> float:
    """F_hat = max(0, (I - I0) / alpha), newtons (paper 3.2).

    alpha is effort units per newton; clipping at zero keeps a baseline dip from reading as a
    pull, which the strain law would otherwise answer by closing harder.
    """
    f = (effort - i0) / alpha
    return f if f > 0.0 else 0.0


def strain_estimate(f_hat: float, k_min: float, diameter_m: float) -> float:
    """r_hat = F_hat / (k_min * D), a fraction (paper 3.3)."""
    return f_hat / (k_min * diameter_m)


def stop_force(epsilon: float, k_min: float, diameter_m: float) -> float:
    """F_hat_stop = epsilon * k_min * D: the force at which the strain law holds (paper 3.4)."""
    return epsilon * k_min * diameter_m


def certified_true_strain(
    epsilon: float, k_min: float, k_true: float, alpha_used: float = 1.0, alpha_true: float = 1.0
) -> float:
    """r_true = epsilon * (k_min / k_true) * (alpha_used / alpha_true) at the stop r_hat = epsilon.

    The true strain at the commanded stop (paper 3.4). It is <= epsilon exactly when
    alpha_used / alpha_true <= k_true / k_min: the stiffness margin absorbs force-calibration
    error up to the stiffness ratio.
    """
    return epsilon * (k_min / k_true) * (alpha_used / alpha_true)


def is_certified(
    k_min: float, k_true: float, alpha_used: float = 1.0, alpha_true: float = 1.0
) -> bool:
    """True when the stop r_hat = epsilon cannot exceed epsilon in true strain (paper 3.4)."""
    return k_true >= k_min and alpha_used / alpha_true <= k_true / k_min
