"""The alpha measurement as the calibration file records it, and its printed summary
(dsgrasp-calibrate-alpha; the format is gripper/calibration.py's)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

from . import calibration_file as cf

if TYPE_CHECKING:
    from .alpha_calibration import AlphaResult

TOOL = "dsgrasp-calibrate-alpha"


def write_alpha(path: Path, result: AlphaResult) -> list[str]:
    """Update (or create) the calibration file with alpha's lower bound and the squeeze's
    sign; every closing's samples go into <path>.alpha.json beside it."""
    b, ref = result.bound, result.reference
    fits = [c.fit for c in result.closings]
    measured = {
        "at": result.measured_at,
        "reference": {
            "kind": ref.kind,
            "k_n_per_m": float(ref.k_n_per_m),
            "rel_uncertainty": float(ref.rel_uncertainty),
            "size_mm": None if ref.size_mm is None else float(ref.size_mm),
        },
        "speed_mm_s": float(result.speed_mm_s),
        "closings": len(result.closings),
        "slope_per_mm": [round(c.squeeze_slope, 4) for c in result.closings],
        "slope_se": [round(f.se, 4) for f in fits],
        "fit_gap_mm": [[round(f.x_lo, 3), round(f.x_hi, 3)] for f in fits],
        "alpha_hat": round(b.alpha_hat, 4),
        "alpha_lower": cf.round_down(b.alpha_lower),
        "confidence": b.confidence,
        "factors": {k: round(v, 5) for k, v in b.factors.items()},
        "jaw_slope_error": b.jaw_slope_error,
        "squeeze_sign_as_read": int(result.sign),
        "measured_with_effort_sign": int(result.robot_sign),
    }
    common = {"robot_type": result.robot_type, "effort_units": result.units}
    notes = cf.update(
        path,
        tool=TOOL,
        values={"control.alpha": cf.round_down(b.alpha_lower)},
        effort_sign=result.effort_sign,
        measured=measured,
        common=common,
    )
    raw = {
        "measured": measured,
        "closings": [
            {
                "gap_mm": c.gap_mm.tolist(),
                "effort": c.effort.tolist(),
                "contact_index": c.contact_index,
                "fit_slice": list(c.fit_slice),
                "free_level": c.free_level,
                "stop": c.stop,
                "nonlinearity": c.nonlinearity,
            }
            for c in result.closings
        ],
    }
    path.with_suffix(".alpha.json").write_text(json.dumps(raw, default=float) + "\n")
    return notes


def summary(result: AlphaResult) -> list[str]:
    b = result.bound
    f = b.factors
    slopes = ", ".join(f"{c.squeeze_slope:.4g}" for c in result.closings)
    return [
        f"squeeze slope per closing ({result.units} per mm): {slopes}",
        f"mean {b.slope:.4g}, standard error within {b.se_within:.2g} / between "
        f"{b.se_between:.2g}; margin {b.margin:.3g} (z {b.z:.3g}, t {b.t:.3g} at "
        f"{b.confidence:g})",
        f"alpha_hat = 1000 x slope / k_ref = {b.alpha_hat:.4g} {result.units}/N",
        f"alpha_lower = alpha_hat x {f['statistical']:.4f} (statistics) x {f['reference']:.4f} "
        f"(reference +{b.rel_uncertainty:.0%}) x {f['jaw']:.4f} (jaw slope +"
        f"{b.jaw_slope_error:.0%}) = {cf.round_down(b.alpha_lower):g} ({b.ratio - 1:+.1%})",
        f"effort sign: a squeeze reads {'positive' if result.sign > 0 else 'NEGATIVE'} with "
        f"effort_sign={result.robot_sign:+g}: effort_sign = {result.effort_sign:+g}",
    ]
