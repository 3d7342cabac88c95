"""The detection floor (paper 6.3) and the certified bound (paper 3.4, 6.1) in a sweep's rows:
floor-vs-speed fits beside the control core's analytic floor, and measured strain beside
eps * k_min / k."""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .cells import fmt_eps, nanmean, to_float


@dataclass
class FloorFit:
    v_persist_mm_s: float | None
    intercept_pct: float
    slope_pct_per_mm_s: float
    n_points: int

    def text(self) -> str:
        tag = (
            "refinement off"
            if self.v_persist_mm_s is None
            else f"v_persist = {self.v_persist_mm_s:g} mm/s"
        )
        return (
            f"{tag}: floor = {self.intercept_pct:.3f} % + "
            f"{self.slope_pct_per_mm_s:.4f} % per mm/s ({self.n_points} trials)"
        )


def floor_fits(rows: Sequence[dict[str, Any]]) -> list[FloorFit]:
    """Linear fit of settled strain at stop against closing speed, one per v_persist series."""
    series: dict[float | None, list[tuple[float, float]]] = defaultdict(list)
    for r in rows:
        if r["method"] != "strain":
            continue
        s = to_float(r["strain_at_stop_pct"])
        if math.isfinite(s):
            series[r.get("v_persist_mm_s")].append((float(r["v_close_mm_s"]), s))
    fits = []
    for vp, pts in sorted(series.items(), key=lambda kv: -1 if kv[0] is None else kv[0]):
        v = np.array([p[0] for p in pts])
        if np.unique(v).size < 2:
            continue
        slope, intercept = np.polyfit(v, np.array([p[1] for p in pts]), 1)
        fits.append(FloorFit(vp, float(intercept), float(slope), len(pts)))
    return fits


def analytic_floor_pct(
    rows: Sequence[dict[str, Any]], v_close_mm_s: float, v_persist_mm_s: float | None
) -> float:
    """Paper 6.3 floor (control core's noise-free bound) at the rows' preset, mean k and D."""
    from lerobot_dsgrasp.control import ControllerConfig, detection_floor
    from lerobot_dsgrasp.sim.effort import get_preset

    strain_rows = [r for r in rows if r["method"] == "strain"]
    preset = get_preset(strain_rows[0].get("effort_preset", "paper"))
    ctrl = ControllerConfig()
    d_mm = nanmean([r.get("cube_diameter_mm") or r.get("diameter_mm") for r in strain_rows])
    k = nanmean([r["k_n_per_m"] for r in strain_rows])
    return 100.0 * detection_floor(
        threshold=preset.threshold,
        alpha=preset.alpha,
        k=k,
        diameter_m=(d_mm if math.isfinite(d_mm) else 40.0) * 1e-3,
        v_close=v_close_mm_s * 1e-3,
        control_period_s=ctrl.control_period_s,
        n_persist=ctrl.detector.n_persist,
        v_persist=None if v_persist_mm_s is None else v_persist_mm_s * 1e-3,
    )


def analytic_floor_fit(
    rows: Sequence[dict[str, Any]], v_persist_mm_s: float | None, speeds: Sequence[float]
) -> FloorFit:
    """The analytic floor is linear in v_close too; its intercept and slope, for the legend."""
    v = np.asarray(sorted(speeds), dtype=float)
    y = [
        analytic_floor_pct(rows, x, None if v_persist_mm_s is None else min(v_persist_mm_s, x))
        for x in v
    ]
    slope, intercept = np.polyfit(v, y, 1)
    return FloorFit(v_persist_mm_s, float(intercept), float(slope), 0)


def floor_fit_markdown(rows: Sequence[dict[str, Any]], fits: Sequence[FloorFit]) -> str:
    lines = ["Settled strain at stop vs closing speed, least-squares line over all trials:", ""]
    speeds = sorted({float(r["v_close_mm_s"]) for r in rows if r["method"] == "strain"})
    for f in fits:
        lines.append(f"- measured, {f.text()}")
        try:
            a = analytic_floor_fit(rows, f.v_persist_mm_s, speeds)
        except (ImportError, ValueError, KeyError):
            continue
        lines.append(
            f"  - analytic (control.detection_floor at the mean k and D): "
            f"{a.intercept_pct:.3f} % + {a.slope_pct_per_mm_s:.4f} % per mm/s"
        )
    return "\n".join(lines) + "\n"


def bound_table(rows: Sequence[dict[str, Any]]) -> list[dict[str, float]]:
    """Measured settled strain per (eps, k) beside the equality case eps * k_min / k."""
    groups: dict[tuple[float, float, float], list[float]] = defaultdict(list)
    for r in rows:
        if r["method"] == "strain":
            groups[
                (float(r["epsilon_pct"]), float(r["k_n_per_m"]), float(r["k_min_n_per_m"]))
            ].append(to_float(r["strain_at_stop_pct"]))
    out = []
    for (eps, k, kmin), vals in sorted(groups.items()):
        a = np.asarray(vals)
        a = a[np.isfinite(a)]
        out.append(
            {
                "epsilon_pct": eps,
                "k_n_per_m": k,
                "k_min_n_per_m": kmin,
                "n": int(a.size),
                "measured_mean_pct": float(a.mean()) if a.size else float("nan"),
                "measured_max_pct": float(a.max()) if a.size else float("nan"),
                "predicted_pct": eps * kmin / k,
            }
        )
    return out


def bound_markdown(rows: Sequence[dict[str, Any]]) -> str:
    lines = [
        "| ε (%) | k (N/m) | n | measured mean (%) | measured max (%) | ε·k_min/k (%) |",
        "|---|---|---|---|---|---|",
    ]
    for b in bound_table(rows):
        lines.append(
            f"| {fmt_eps(b['epsilon_pct'])} | {b['k_n_per_m']:g} | {b['n']} | "
            f"{b['measured_mean_pct']:.3f} | {b['measured_max_pct']:.3f} | "
            f"{b['predicted_pct']:.3f} |"
        )
    return "\n".join(lines) + "\n"


def bound_exceedance(rows: Sequence[dict[str, Any]], eps_min_pct: float = 0.7) -> dict[str, Any]:
    """Paper 6.1: share of strain trials at eps >= eps_min whose settled strain exceeded eps,
    over all of them and over the certified ones only (eps at or above the detection floor of
    the controller's stiffness range: the trial's `below_floor` is False)."""
    sel = [r for r in rows if r["method"] == "strain" and float(r["epsilon_pct"]) >= eps_min_pct]

    def over(r: dict) -> bool:
        return to_float(r["strain_at_stop_pct"]) > float(r["epsilon_pct"])

    def excess(rs: list[dict]) -> float:
        return max(
            (to_float(r["strain_at_stop_pct"]) - float(r["epsilon_pct"]) for r in rs),
            default=float("nan"),
        )

    cert = [r for r in sel if not r.get("below_floor", False)]
    over_all = [r for r in sel if over(r)]
    over_cert = [r for r in cert if over(r)]
    return {
        "eps_min_pct": eps_min_pct,
        "n": len(sel),
        "n_over": len(over_all),
        "over_pct": 100.0 * len(over_all) / len(sel) if sel else float("nan"),
        "k_of_over": sorted({float(r["k_n_per_m"]) for r in over_all}),
        "n_certified": len(cert),
        "n_over_certified": len(over_cert),
        "over_certified_pct": 100.0 * len(over_cert) / len(cert) if cert else float("nan"),
        "k_of_over_certified": sorted({float(r["k_n_per_m"]) for r in over_cert}),
        "max_excess_certified_pct": excess(over_cert),
    }
