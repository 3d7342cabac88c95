"""Trials drawn from continuous ranges instead of a grid: the `robustness` preset's design.

A `DesignConfig` (the `design:` block of a sweep YAML) names a seeded sampler, the number of
trials and the ranges; `draw_trials` turns it into TrialConfigs in three strata, each its own
sequence so that a smaller design is a prefix of a larger one with the same seed (the quick
form's trials are the full form's first ones, and resume keeps them):

- corner: where the certificate binds (docs/method.md): k in [k_min, (1 + corner_k_span)
  k_min], D the smallest declared, epsilon at the certified floor there; enough trials to
  resolve the certificate's risk (0 exceedances in 30 000 bound it below 1e-4 at 95 %);
- broad: k over [k_min, k_max], D, closing speed, noise, friction and the contact phase over
  their ranges, epsilon from the floor at the trial's D to epsilon_max, and the controller's
  alpha too large by up to k / k_min (the slack paper 3.4 allows);
- miscalibration: as broad but with k near k_min (within miscalibration_k_span), where a wrong
  alpha binds, and the controller told a noise sigma and an alpha off the truth by the factors
  drawn (`told_sigma_factor`, `told_alpha_factor`): the axis that leaves the certificate,
  reported on its own.

Every trial's seed is its stratum's block (STRATUM_SEED_BLOCK) plus its index, so a result row
says which stratum it came from (`stratum_of`). The object family is every trial's
`object_shape` (cube, bar, or mixed: cube or bar per trial seed, half each, sim/draws.py).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lerobot_dsgrasp.control import EPSILON_MAX
from lerobot_dsgrasp.control.validation import check_types
from lerobot_dsgrasp.sim.trial_config import (
    CONTROL_PERIOD_S,
    OBJECT_FAMILIES,
    TrialConfig,
    build_controller,
)

SAMPLERS = ("halton", "random")
PROBE_EPSILON_PCT = 100.0 * EPSILON_MAX  # where a floor is asked (above any floor)
STRATA = ("corner", "broad", "miscalibration")
STRATUM_SEED_BLOCK = 10**7
_PRIMES = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37)
N_WARM, SPARE_TICKS = 10, 10  # the trial's default free travel: warm-up + 10 ticks


@dataclass
class DesignConfig:
    """A seeded draw of trials (studies.design). Ranges are [low, high]."""

    # halton: a low-discrepancy sequence shifted by a seeded random vector (Cranley-Patterson);
    # random: independent uniform draws. Both from `seed` alone.
    sampler: str = "halton"
    seed: int = 0
    n_trials: int = 100_000  # the full form; --design.n_trials=200 is the quick one
    corner_share: float = 0.3
    miscalibration_share: float = 0.2  # broad takes the rest
    corner_k_span: float = 0.05  # corner: k within this fraction above k_min
    # miscalibration: k within this fraction above k_min, where a wrong alpha binds (its
    # excess over the certificate's allowance is told_alpha_factor x k_min / k)
    miscalibration_k_span: float = 0.25
    diameter_mm: list[float] = field(default_factory=lambda: [35.0, 45.0])
    v_close_mm_s: list[float] = field(default_factory=lambda: [2.0, 6.0])
    epsilon_max_pct: float = 3.0
    noise_scale: list[float] = field(default_factory=lambda: [0.75, 1.5])
    friction: list[float] = field(default_factory=lambda: [1.0, 5.0])
    told_sigma_factor: list[float] = field(default_factory=lambda: [0.5, 1.0])
    told_alpha_factor: list[float] = field(default_factory=lambda: [0.8, 2.0])
    # the object family: cube | bar (D x 1.6 D x D) | mixed (either, per trial seed)
    object_shape: str = "cube"

    def __post_init__(self) -> None:
        # types first, by name (the ranges need the trial: validate_design)
        check_types(self, DesignConfig, "design.")


def _bad(name: str, value: Any, accepted: str) -> ValueError:
    return ValueError(f"design.{name}={value!r} is invalid: expected {accepted}")


def _range(name: str, value: Any, low: float, high: float) -> tuple[float, float]:
    ok = isinstance(value, list | tuple) and len(value) == 2
    ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    ok = ok and all(math.isfinite(v) and low <= v <= high for v in value) and value[0] <= value[1]
    if not ok:
        raise _bad(name, value, f"[low, high] with {low:g} <= low <= high <= {high:g}")
    return float(value[0]), float(value[1])


def validate_design(d: DesignConfig, trial: TrialConfig) -> None:
    if d.sampler not in SAMPLERS:
        raise _bad("sampler", d.sampler, " | ".join(SAMPLERS))
    for name, low in (("seed", 0), ("n_trials", 1)):
        value = getattr(d, name)
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            raise _bad(name, value, f"an integer >= {low}")
    if d.n_trials > STRATUM_SEED_BLOCK:
        raise _bad("n_trials", d.n_trials, f"at most {STRATUM_SEED_BLOCK}")
    for name in ("corner_share", "miscalibration_share"):
        value = getattr(d, name)
        if not isinstance(value, int | float) or not 0 <= value <= 1:
            raise _bad(name, value, "a share in [0, 1]")
    if d.corner_share + d.miscalibration_share > 1:
        raise _bad(
            "corner_share",
            d.corner_share,
            f"a share in [0, 1 - miscalibration_share] = [0, {1 - d.miscalibration_share:g}]",
        )
    for name in ("corner_k_span", "miscalibration_k_span"):
        value = getattr(d, name)
        if not isinstance(value, int | float) or not 0 <= value <= 4:
            raise _bad(name, value, "a fraction in [0, 4] of k_min")
    _range("diameter_mm", d.diameter_mm, 30.0, 50.0)
    _range("v_close_mm_s", d.v_close_mm_s, 0.5, 20.0)
    _range("noise_scale", d.noise_scale, 0.1, 10.0)
    _range("friction", d.friction, 0.1, 10.0)
    _range("told_sigma_factor", d.told_sigma_factor, 0.1, 10.0)
    _range("told_alpha_factor", d.told_alpha_factor, 0.1, 10.0)
    if d.object_shape not in OBJECT_FAMILIES:
        raise _bad("object_shape", d.object_shape, " | ".join(OBJECT_FAMILIES))
    if not isinstance(d.epsilon_max_pct, int | float) or not 0 < d.epsilon_max_pct <= 10:
        raise _bad("epsilon_max_pct", d.epsilon_max_pct, "a strain bound in (0, 10] %")


def stratum_sizes(d: DesignConfig) -> dict[str, int]:
    corner = round(d.n_trials * d.corner_share)
    mis = round(d.n_trials * d.miscalibration_share)
    return {"corner": corner, "broad": d.n_trials - corner - mis, "miscalibration": mis}


def stratum_of(seed: int) -> str:
    return STRATA[min(int(seed) // STRATUM_SEED_BLOCK, len(STRATA) - 1)]


def unit_points(sampler: str, seed: int, stratum: int, n: int, dims: int) -> np.ndarray:
    """n points in [0, 1)^dims: the first n of the stratum's sequence (prefix-stable)."""
    rng = np.random.default_rng([seed, 97, stratum])
    if sampler == "random":
        return rng.random((n, dims))
    shift = rng.random(dims)
    index = np.arange(1, n + 1)
    cols = [(_radical_inverse(index, _PRIMES[j]) + shift[j]) % 1.0 for j in range(dims)]
    return np.stack(cols, axis=1) if n else np.zeros((0, dims))


def _radical_inverse(index: np.ndarray, base: int) -> np.ndarray:
    out = np.zeros(index.shape, dtype=float)
    frac = 1.0 / base
    i = index.copy()
    while i.any():
        out += (i % base) * frac
        i //= base
        frac /= base
    return out


def _lerp(u: float, lo_hi: tuple[float, float], digits: int) -> float:
    return round(lo_hi[0] + u * (lo_hi[1] - lo_hi[0]), digits)


def _on_lattice(u: float, lo_hi: tuple[float, float], step: float) -> float:
    """u in [0, 1) to one of the lattice points from low to high (both ends included)."""
    n = max(1, math.floor((lo_hi[1] - lo_hi[0]) / step + 1e-9) + 1)
    return round(lo_hi[0] + min(n - 1, math.floor(u * n)) * step, 6)


def _ceil_pct(x_pct: float) -> float:
    eps = math.ceil(x_pct * 1000.0) / 1000.0
    return eps if eps >= x_pct else round(eps + 0.001, 3)  # never below the floor it rounds


# The settings the certified floor's latch model depends on (docs/method.md: closing speed,
# the noise and alpha the controller is told) are drawn on these lattices, not continuously:
# each new setting costs the control core 0.13-0.23 s of CPU of latch-quantile computation
# (2 to 6 mm/s), in the driver and again in every worker that meets it (the full form has
# 380 settings, the quick form 109).
# k, D, epsilon, friction and the contact phase, which it does not depend on, are continuous.
LATTICE = {
    "v_close_mm_s": 1.0,
    "noise_scale": 0.25,
    "told_sigma_factor": 0.25,
    "told_alpha_factor": 0.4,
    "alpha_slack": 0.5,  # broad: told alpha from 1 to k / k_min in these steps
}


class _Floors:
    """The certified floor (percent) the trial's controller computes, cached per setting.

    The floor does not depend on epsilon, so it is asked at the largest epsilon there is: an
    epsilon below the floor would have the control core work out, for its warning, which
    slower close would reach it (about ten latch models more, 1.4 s per setting)."""

    def __init__(self, base: TrialConfig):
        self.base = base
        self.cache: dict[tuple, float] = {}

    def __call__(self, d_mm: float, **told: float) -> float:
        key = (d_mm, *sorted(told.items()))
        if key not in self.cache:
            cfg = dataclasses.replace(
                self.base, diameter_mm=d_mm, epsilon_pct=PROBE_EPSILON_PCT, **told
            )
            self.cache[key] = 100.0 * build_controller(cfg, d_mm).floor
        return self.cache[key]


def draw_trials(d: DesignConfig, trial: TrialConfig) -> list[TrialConfig]:
    """The design's trials, stratum by stratum, each validated on construction."""
    validate_design(d, trial)
    k_min, k_max = trial.k_min_n_per_m, trial.k_max_n_per_m
    ranges = {
        "d": _range("diameter_mm", d.diameter_mm, 30.0, 50.0),
        "v": _range("v_close_mm_s", d.v_close_mm_s, 0.5, 20.0),
        "noise": _range("noise_scale", d.noise_scale, 0.1, 10.0),
        "mu": _range("friction", d.friction, 0.1, 10.0),
        "ts": _range("told_sigma_factor", d.told_sigma_factor, 0.1, 10.0),
        "ta": _range("told_alpha_factor", d.told_alpha_factor, 0.1, 10.0),
    }
    base = dataclasses.replace(trial, method="strain", record_trace=False)
    floors = _Floors(base)
    out: list[TrialConfig] = []
    for s, (name, n) in enumerate(stratum_sizes(d).items()):
        u = unit_points(d.sampler, d.seed, s, n, 9)
        for i in range(n):
            p = u[i]
            if name == "corner":
                k = _lerp(p[0], (k_min, min(k_max, k_min * (1 + d.corner_k_span))), 0)
                d_mm = ranges["d"][0]
            elif name == "miscalibration":
                k = _lerp(p[0], (k_min, min(k_max, k_min * (1 + d.miscalibration_k_span))), 0)
                d_mm = _lerp(p[1], ranges["d"], 1)
            else:
                k = _lerp(p[0], (k_min, k_max), 0)
                d_mm = _lerp(p[1], ranges["d"], 1)
            v = _on_lattice(p[2], ranges["v"], LATTICE["v_close_mm_s"])
            told = {"noise_scale": _on_lattice(p[3], ranges["noise"], LATTICE["noise_scale"])}
            if name == "broad":  # alpha told too large by up to the slack k / k_min allows
                slack = (1.0, k / k_min)
                told["told_alpha_factor"] = _on_lattice(p[5], slack, LATTICE["alpha_slack"])
            elif name == "miscalibration":
                ts, ta = LATTICE["told_sigma_factor"], LATTICE["told_alpha_factor"]
                told["told_sigma_factor"] = _on_lattice(p[5], ranges["ts"], ts)
                told["told_alpha_factor"] = _on_lattice(p[6], ranges["ta"], ta)
            over = dict(
                allow_below_floor=False,  # each drawn epsilon is at or above its floor
                k_n_per_m=k,
                diameter_mm=d_mm,
                v_close_mm_s=v,
                v_persist_mm_s=None if base.v_persist_mm_s is None else min(base.v_persist_mm_s, v),
                friction=_lerp(p[4], ranges["mu"], 2),
                object_shape=d.object_shape,
                seed=s * STRATUM_SEED_BLOCK + i,
                **told,
            )
            floor = floors(d_mm, **told, v_close_mm_s=v, v_persist_mm_s=over["v_persist_mm_s"])
            if name == "corner":
                eps = _ceil_pct(floor)
            else:
                eps = _ceil_pct(floor + p[7] * max(0.0, d.epsilon_max_pct - floor))
            # the contact phase: free travel of the default opening plus a fraction of a tick
            tick_mm = v * CONTROL_PERIOD_S
            opening = max(2.0, (N_WARM + SPARE_TICKS) * tick_mm) + float(p[8]) * tick_mm
            over["opening_mm"] = round(min(30.0, opening), 4)
            try:
                out.append(dataclasses.replace(base, epsilon_pct=eps, **over))
            except ValueError as err:
                raise ValueError(f"design stratum {name} trial {i}: {err}") from err
    # trials of one setting side by side: a worker's chunk then meets few new latch models
    return sorted(out, key=_setting_key)


def _setting_key(t: TrialConfig) -> tuple:
    return (
        t.v_close_mm_s,
        t.noise_scale,
        t.told_sigma_factor,
        t.told_alpha_factor,
        t.seed,
    )
