"""The numbers behind a fault code, for the one log line a robot prints (control/guard.py's
checks raise the codes; this says what each one measured)."""

from __future__ import annotations

from .faults import FaultCode


def fault_detail(code: FaultCode, guard, state, detector) -> str:
    """The numbers behind a fault, for the one log line a robot prints."""
    c, mm = guard.cfg, 1e3
    sizes = f"the declared sizes {c.net_diameter_m * mm:g}-{c.max_latch_gap_m * mm:g} mm"
    if code == FaultCode.NO_LATCH and state.push_tick is not None:
        return (
            f"the goal reached the net at gap {guard.limit() * mm:.2f} mm during a push (a "
            f"latch wider than the object at tick {state.push_tick}) before its bound ran out"
        )
    if code == FaultCode.NO_LATCH:
        return (
            f"the goal reached the net at gap {guard.limit() * mm:.2f} mm (the smallest "
            f"declared {c.net_diameter_m * mm:g} mm less epsilon, less the "
            f"{c.net_tolerance_m * mm:.2g} mm tolerance) without a contact latch: no object "
            f"within {sizes} (one smaller than declared), or a contact the effort reading "
            "does not show"
        )
    if code == FaultCode.PUSH_FORCE:
        return (
            f"the pushed object's strain bound reached epsilon (U = {state.ucb * 100:.3g} %) "
            f"with the jaw at {state.gap_m * mm:.2f} mm, wider than the largest declared "
            f"object ({sizes}) plus the {c.net_tolerance_m * mm:.2g} mm "
            "tolerance: a push too hard for epsilon, an obstacle, or an object larger than declared"
        )
    if code == FaultCode.LATCH_GAP:
        return (
            f"the latch fired at gap {state.x_c * mm:.2f} mm, wider than the largest "
            f"declared object ({sizes}: diameter_mm +- diameter_tolerance_mm, or "
            f"min/max_diameter_mm) plus the {c.net_tolerance_m * mm:.2g} mm tolerance"
        )
    if code == FaultCode.BASELINE_SPREAD:
        return (
            f"the warm-up's spread {detector.spread:.4g} is above {guard.spread_limit:.4g} "
            f"(what detector.noise_sigma={c.noise_sigma:g} reaches once in 1e6)"
        )
    if code == FaultCode.BASELINE_LEVEL:
        return (
            f"the baseline {detector.i0:.4g} is outside detector.rest_level="
            f"{c.rest_level:g} +- rest_allowance={c.rest_allowance:g}"
        )
    if code == FaultCode.HIDDEN_CONTACT:
        cue, lead, v = c.tracking, guard.lead_m, guard.lead_speed
        free = cue.free_lead_m + v * cue.lag_s
        return (
            f"the jaw lagged its goal by {lead * mm:.2f} mm, {(lead - free) * mm:.2f} mm more "
            f"than a free close's {free * mm:.2f} mm: {cue.force(lead, v):.2f} N through the "
            f"servo's gain (the cue trips at {cue.trip_force_n:.2f} N), with no contact latch "
            f"(the effort reads {state.f_hat:.2f} N): a contact the effort reading does not show"
        )
    if code == FaultCode.STUCK_EFFORT:
        return f"the effort read {state.effort:.6g} {c.stuck_ticks} times in a row"
    return code.reason
