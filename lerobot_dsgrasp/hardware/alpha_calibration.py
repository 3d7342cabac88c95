"""Measure alpha (effort units per newton) on a reference of known stiffness, as a lower bound.

At k = k_min the strain guarantee has no room for an over-estimated alpha (paper 3.4: it
holds iff alpha_used / alpha_true <= k / k_min), so the robot must run with an alpha that is
at or below the true one. Procedure, per closing (the robot's own gate closing slowly with a
detector that cannot latch, hardware/probe.py):

1. open to `open_request` (a few mm wider than the reference), rest;
2. close at `speed_mm_s`; the first `n_free` moving samples give the free-closing level L0
   and its noise s0;
3. contact: |effort - L0| >= detect_sigma * s0 for N_persist ticks in a row; the sign of that
   rise is the squeeze's;
4. stop at max_force_n above L0 (converted with the robot's configured alpha) or max_travel_mm
   past the contact, and open again;
5. fit effort against gap with an intercept from `transient_mm` past the contact to the stop
   (the linear part: the start transient is skipped, the halves must agree within
   `max_nonlinearity`).

The bound over the closings is hardware/alpha_fit.py's.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from lerobot_dsgrasp.control.validation import (
    require_in_range,
    require_int_at_least,
    require_optional,
    require_positive,
)
from lerobot_dsgrasp.gripper import telemetry as tm

from .alpha_fit import AlphaBound, LineFit, alpha_bound, fit_line, nonlinearity
from .probe import (
    MOTION_MM,
    Ticker,
    closed_request,
    effort_units,
    open_request,
    quiet_probe,
    reopened_on_interrupt,
)
from .probe import robot_sign as get_robot_sign

REFERENCE_KINDS = ("spring", "block")


@dataclass
class Reference:
    """The object of known stiffness between the jaws."""

    kind: str = "spring"  # spring (a stated rate) | block (measured with a scale and a ruler)
    # Stiffness along the squeeze, N/m (a spring's rate; a block's from docs/hardware.md).
    k_n_per_m: float | None = None
    # Bound on its relative error: the true k is at most k_n_per_m * (1 + rel_uncertainty).
    rel_uncertainty: float | None = None
    size_mm: float | None = None  # its size between the jaws (checks the start gap)

    def __post_init__(self) -> None:
        if self.kind not in REFERENCE_KINDS:
            raise ValueError(
                f"reference.kind={self.kind!r} is invalid: expected {' | '.join(REFERENCE_KINDS)}"
            )
        require_optional(require_in_range, "reference.k_n_per_m", self.k_n_per_m, 10.0, 1e6, "N/m")
        require_optional(
            require_in_range, "reference.rel_uncertainty", self.rel_uncertainty, 0.0, 0.5,
            "fraction", False,
        )  # fmt: skip
        require_optional(require_positive, "reference.size_mm", self.size_mm, "mm")

    def require_stated(self) -> None:
        """The two numbers nobody can default for the user."""
        if self.k_n_per_m is None:
            raise ValueError(
                "reference.k_n_per_m=None is invalid: expected the reference's stiffness in N/m "
                "(a spring's stated rate, or a block measured as docs/hardware.md step 3 says)"
            )
        if self.rel_uncertainty is None:
            raise ValueError(
                "reference.rel_uncertainty=None is invalid: expected a bound on the stiffness's "
                "relative error, a fraction in [0, 0.5] (0.1 for a spring rated +-10 %)"
            )


@dataclass
class AlphaProcedure:
    n_closings: int = 8  # t_7 = 4.79 at 0.999: fewer closings cost the bound a lot
    speed_mm_s: float = 0.5
    open_request: float | None = None  # gripper units, a few mm wider than the reference
    open_ticks: int = 25
    open_units_per_tick: float = 1.0
    skip_ticks: int = 5  # moving samples dropped after motion starts
    n_free: int = 25  # free-closing samples before contact (the level L0)
    detect_sigma: float = 5.0  # contact: |effort - L0| >= this many s0 for N_persist ticks
    transient_mm: float = 0.3  # the fit starts this far past the detected contact
    max_force_n: float = 4.0  # stop here above L0 (with the robot's configured alpha)
    max_travel_mm: float = 4.0  # or this far past the contact
    min_fit_points: int = 50
    min_fit_travel_mm: float = 0.5
    max_nonlinearity: float = 0.15  # halves' slopes may differ by this fraction
    confidence: float = 0.999  # one-sided, of the statistical term of the bound
    max_ticks: int = 20000  # per closing
    stall_ticks: int = 100  # no closing progress for this long: blocked, open and stop
    pace: bool = True

    def __post_init__(self) -> None:
        require_int_at_least("procedure.n_closings", self.n_closings, 2)
        require_in_range("procedure.speed_mm_s", self.speed_mm_s, 0.0, 5.0, "mm/s")
        require_int_at_least("procedure.open_ticks", self.open_ticks, 1)
        require_positive("procedure.open_units_per_tick", self.open_units_per_tick)
        require_int_at_least("procedure.skip_ticks", self.skip_ticks, 0)
        require_int_at_least("procedure.n_free", self.n_free, 5)
        require_in_range("procedure.detect_sigma", self.detect_sigma, 2.0, 50.0, "sigmas")
        require_in_range("procedure.transient_mm", self.transient_mm, 0.0, 10.0, "mm", False)
        require_positive("procedure.max_force_n", self.max_force_n, "N")
        require_positive("procedure.max_travel_mm", self.max_travel_mm, "mm")
        require_int_at_least("procedure.min_fit_points", self.min_fit_points, 10)
        require_positive("procedure.min_fit_travel_mm", self.min_fit_travel_mm, "mm")
        require_in_range("procedure.max_nonlinearity", self.max_nonlinearity, 0.0, 1.0)
        require_in_range("procedure.confidence", self.confidence, 0.5, 1.0, "probability")
        require_int_at_least("procedure.max_ticks", self.max_ticks, 100)
        require_int_at_least("procedure.stall_ticks", self.stall_ticks, 10)


@dataclass
class SqueezeClosing:
    gap_mm: np.ndarray  # every moving sample after skip_ticks
    effort: np.ndarray
    free_level: float
    free_sigma: float
    contact_index: int
    contact_gap_mm: float
    stop: str  # why the closing ended
    fit: LineFit | None = None
    fit_slice: tuple[int, int] = (0, 0)
    nonlinearity: float = float("nan")
    sign: int = 0  # +1: the effort rises as the jaw squeezes (in the robot's frame)

    @property
    def squeeze_slope(self) -> float:
        """Effort units per mm of closing, in the squeeze's own sign (> 0)."""
        return -self.sign * self.fit.slope


@dataclass
class AlphaResult:
    closings: list[SqueezeClosing]
    bound: AlphaBound
    sign: int  # the squeeze's sign in the robot's frame
    robot_sign: float
    effort_sign: float  # what the file carries: robot_sign * sign
    reference: Reference
    speed_mm_s: float
    units: str
    robot_type: str
    measured_at: str = field(default_factory=lambda: time.strftime("%Y-%m-%dT%H:%M:%S"))


def _contact(effort: np.ndarray, start: int, level: float, limit: float, n_persist: int) -> int:
    """First index of n_persist samples in a row at least `limit` from `level`; -1 if none."""
    run = 0
    for i in range(start, effort.size):
        run = run + 1 if abs(effort[i] - level) >= limit else 0
        if run >= n_persist:
            return i - n_persist + 1
    return -1


def squeeze(robot, proc: AlphaProcedure, open_pos: float) -> SqueezeClosing:
    """One closing on the reference (steps 1-4 of the module docstring), then its fit."""
    cfg = robot.config
    tick = Ticker(robot, proc.pace)
    tick.ramp_gripper(open_pos, proc.open_units_per_tick)
    for _ in range(max(proc.open_ticks, cfg.control.detector.n_warm)):
        tick(open_pos)
    n_persist = int(cfg.control.detector.n_persist)
    max_rise = proc.max_force_n * float(cfg.control.alpha)
    closed = closed_request(cfg)
    start_gap = float(tick.obs[tm.GAP_MM])
    gaps, efforts = [], []
    moving, contact, stop = 0, -1, ""
    progress_gap, progress_tick = start_gap, 0
    level = noise = float("nan")
    for t in range(proc.max_ticks):
        obs = tick(closed)
        if obs[tm.FAULT] > 0.5:
            continue
        gap = float(obs[tm.GAP_MM])
        if gap < progress_gap - MOTION_MM:
            progress_gap, progress_tick = gap, t
        elif t - progress_tick > proc.stall_ticks + cfg.control.detector.n_warm:
            stop = "stalled"
            break
        if gap > start_gap - MOTION_MM:
            continue  # not moving yet (the controller's warm-up at rest)
        moving += 1
        if moving <= proc.skip_ticks:
            continue
        gaps.append(gap)
        efforts.append(float(obs[tm.EFFORT]))
        e = np.asarray(efforts)
        if len(efforts) == proc.n_free:
            level, noise = float(np.median(e)), float(np.std(e, ddof=1))
            noise = max(noise, 0.5 * float(cfg.control.detector.effort_quantum), 1e-9)
        if len(efforts) <= proc.n_free:
            continue
        if contact < 0:
            contact = _contact(e, proc.n_free, level, proc.detect_sigma * noise, n_persist)
            continue
        if abs(e[-1] - level) >= max_rise:
            stop = "max_force_n"
            break
        if gaps[contact] - gap >= proc.max_travel_mm:
            stop = "max_travel_mm"
            break
    else:
        stop = "max_ticks"
    tick.reopen(open_pos)
    g, e = np.asarray(gaps), np.asarray(efforts)
    if len(efforts) <= proc.n_free or contact < 0:
        where = f"from {start_gap:.1f} to {g[-1]:.1f} mm" if g.size else f"at {start_gap:.1f} mm"
        raise RuntimeError(
            f"no contact while closing {where} ({stop or 'no progress'}): the reference must "
            f"be between the jaws, at least {proc.n_free} ticks of free closing "
            f"({proc.n_free * proc.speed_mm_s * cfg.control.control_period_s:.2g} mm) after the "
            "jaw starts moving; set procedure.open_request a few mm wider than it"
        )
    if stop in ("stalled", "max_ticks"):
        raise RuntimeError(
            f"the jaw {'stopped' if stop == 'stalled' else 'was still closing'} at "
            f"{g[-1]:.2f} mm before max_force_n={proc.max_force_n:g} or max_travel_mm="
            f"{proc.max_travel_mm:g}; it was opened again. Is the reference stiffer than the "
            "servo can squeeze at this torque limit? Lower max_force_n"
        )
    closing = SqueezeClosing(g, e, level, noise, contact, float(g[contact]), stop)
    return fit_closing(closing, proc)


def fit_closing(c: SqueezeClosing, proc: AlphaProcedure) -> SqueezeClosing:
    """Step 5: the fit window, the fit, its linearity and the squeeze's sign."""
    past = c.contact_gap_mm - c.gap_mm
    idx = np.flatnonzero((past >= proc.transient_mm) & (np.arange(c.gap_mm.size) > c.contact_index))
    if idx.size < proc.min_fit_points or np.ptp(c.gap_mm[idx]) < proc.min_fit_travel_mm:
        travel = float(np.ptp(c.gap_mm[idx])) if idx.size else 0.0
        raise RuntimeError(
            f"only {idx.size} samples over {travel:.2f} mm past the start transient (contact at "
            f"{c.contact_gap_mm:.2f} mm, stop: {c.stop}); expected min_fit_points="
            f"{proc.min_fit_points} over min_fit_travel_mm={proc.min_fit_travel_mm:g}: raise "
            "max_force_n, use a softer reference, or lower speed_mm_s"
        )
    lo, hi = int(idx[0]), int(idx[-1]) + 1
    x, y = c.gap_mm[lo:hi], c.effort[lo:hi]
    fit = fit_line(x, y)
    bent = nonlinearity(x, y)
    if bent > proc.max_nonlinearity:
        raise RuntimeError(
            f"the load is not linear in the gap between {fit.x_lo:.2f} and {fit.x_hi:.2f} mm: "
            f"the two halves' slopes differ by {bent:.0%} (max_nonlinearity="
            f"{proc.max_nonlinearity:g}); lower max_force_n, raise transient_mm, or use a "
            "reference that is linear over this range (a spring)"
        )
    sign = 1 if fit.slope < 0 else -1  # the gap shrinks as the jaw squeezes
    return dataclasses.replace(c, fit=fit, fit_slice=(lo, hi), nonlinearity=bent, sign=sign)


def combine(
    closings: list[SqueezeClosing], reference: Reference, proc: AlphaProcedure,
    jaw_slope_error: float,
) -> tuple[int, AlphaBound]:  # fmt: skip
    """The squeeze's sign (the same on every closing, well clear of the noise) and the bound."""
    signs = {c.sign for c in closings}
    if len(signs) != 1:
        slopes = ", ".join(f"{-c.fit.slope:+.3g}" for c in closings)
        raise RuntimeError(
            f"the effort rose on some closings and fell on others (slopes {slopes} per mm of "
            "closing): is the reference seated the same way each time?"
        )
    sign = signs.pop()
    for c in closings:
        if c.squeeze_slope < 5.0 * c.fit.se:
            raise RuntimeError(
                f"the slope {c.squeeze_slope:.3g} +- {c.fit.se:.2g} per mm is within 5 standard "
                "errors of zero: the reference does not load the jaw (too soft?)"
            )
    bound = alpha_bound(
        [c.squeeze_slope for c in closings],
        [c.fit.se for c in closings],
        k_ref=float(reference.k_n_per_m),
        rel_uncertainty=float(reference.rel_uncertainty),
        jaw_slope_error=float(jaw_slope_error),
        confidence=proc.confidence,
    )
    if bound.alpha_lower <= 0.0:
        raise RuntimeError(
            f"the slope's margin {bound.margin:.3g} is larger than the slope {bound.slope:.3g}: "
            "too noisy to bound alpha; add closings or raise max_force_n"
        )
    return sign, bound


def measure(robot, reference: Reference, proc: AlphaProcedure, progress=None) -> AlphaResult:
    """Every closing on a connected probe robot, and the bound."""
    reference.require_stated()
    cfg = robot.config
    open_pos = open_request(cfg, proc.open_request)
    closings = []
    for _ in range(proc.n_closings):
        with quiet_probe(), reopened_on_interrupt(robot, open_pos, proc.pace):
            closings.append(squeeze(robot, proc, open_pos))
        if reference.size_mm is not None:
            first = closings[-1].gap_mm[0]
            if first < reference.size_mm:
                raise RuntimeError(
                    f"the closing started at {first:.1f} mm, inside reference.size_mm="
                    f"{reference.size_mm:g}: open wider (procedure.open_request)"
                )
        if progress is not None:
            progress()
    sign, bound = combine(closings, reference, proc, cfg.control.jaw_slope_error)
    rs = get_robot_sign(cfg)
    return AlphaResult(
        closings, bound, sign, rs, rs * sign, reference, proc.speed_mm_s, effort_units(cfg),
        str(cfg.type),
    )  # fmt: skip
