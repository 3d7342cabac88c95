"""The robustness study's report (configs/sweep/robustness.yaml, studies/design.py): the
certificate's exceedance rate with a confidence interval per stratum, the miscalibration axis,
where in parameter space exceedances and damage occur (PNG), and the safe epsilon / closing
speed region of the declared ranges (what `dsgrasp-plan` recommends from).

An exceedance is a trial whose true strain passed its epsilon at any tick (peak_strain_pct >
epsilon_pct): close, hold, lift and top hold all count. The corner and broad strata are inside
the certificate (epsilon at or above the certified floor, the controller told the truth, or an
alpha too large by no more than k / k_min), so their rate is the certificate's; the
miscalibration stratum is outside it on purpose and is reported by how far.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_dsgrasp.studies.certificate import clopper_pearson_upper
from lerobot_dsgrasp.studies.design import stratum_of

from .files import save_figure

EPS_BIN_PCT = 0.25  # width of the safe region's epsilon bins
CERTIFIED = ("corner", "broad")


def exceeded(row: dict[str, Any]) -> bool:
    return float(row["peak_strain_pct"]) > float(row["epsilon_pct"])


def interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Two-sided Clopper-Pearson interval of a binomial rate."""
    if n == 0:
        return 0.0, 1.0
    tail = 1.0 - (1.0 - confidence) / 2.0
    hi = clopper_pearson_upper(k, n, tail)
    lo = 0.0 if k == 0 else 1.0 - clopper_pearson_upper(n - k, n, tail)
    return lo, hi


def alpha_excess(row: dict[str, Any]) -> float:
    """The controller's alpha over what the certificate tolerates (> 1: outside it)."""
    return float(row["told_alpha_factor"]) * float(row["k_min_n_per_m"]) / float(row["k_n_per_m"])


def _summary(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    n = len(rows)
    k = sum(exceeded(r) for r in rows)
    lo, hi = interval(k, n)
    excess = [float(r["peak_strain_pct"]) - float(r["epsilon_pct"]) for r in rows]
    return {
        "n": n,
        "exceed": k,
        "rate": k / n if n else math.nan,
        "ci": (lo, hi),
        "upper_95": clopper_pearson_upper(k, n) if n else 1.0,
        "worst_excess_pct": max(excess) if excess else math.nan,
        "damage": sum(bool(r["damage"]) for r in rows),
        "success": sum(bool(r["success"]) for r in rows),
    }


def by_stratum(rows: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    groups: dict[str, list] = {}
    for r in rows:
        groups.setdefault(stratum_of(r["seed"]), []).append(r)
    out = {
        name: _summary(groups[name])
        for name in ("corner", "broad", "miscalibration")
        if name in groups
    }
    out["certified (corner + broad)"] = _summary([r for s in CERTIFIED for r in groups.get(s, [])])
    return out


def digest_lines(rows: Sequence[dict[str, Any]]) -> list[str]:
    """One terminal line per stratum (the sweep summary of a design)."""
    out = []
    for name, s in by_stratum(rows).items():
        if s["n"]:
            out.append(
                f"  {name:<27} n={s['n']:<6} exceeded {s['exceed']} ({_fmt_rate(s)}), "
                f"upper 95 % {s['upper_95']:.1e}, damage {s['damage']}, "
                f"grasp {100 * s['success'] / s['n']:.0f} %"
            )
    return out


def _fmt_rate(s: dict[str, Any]) -> str:
    lo, hi = s["ci"]
    return f"{s['rate']:.2e} [{lo:.1e}, {hi:.1e}]"


def robustness_markdown(rows: Sequence[dict[str, Any]], risk: float) -> str:
    lines = [
        "# Robustness: the certificate over continuous ranges",
        "",
        f"Exceedance: true strain above epsilon at any tick. Risk the certificate states: "
        f"{risk:.0e} per grasp; a stratum resolves it when its one-sided 95 % upper bound is "
        f"below it (0 exceedances need {math.ceil(-math.log(0.05) / risk)} trials).",
        "",
        "| stratum | trials | exceedances | rate [95 % CI] | upper 95 % | resolves the risk | "
        "worst excess (%) | damage | grasp |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, s in by_stratum(rows).items():
        if not s["n"]:
            continue
        verdict = (
            "yes" if s["upper_95"] <= risk else ("no: exceeded" if s["exceed"] else "no: too few")
        )
        lines.append(
            f"| {name} | {s['n']} | {s['exceed']} | {_fmt_rate(s)} | {s['upper_95']:.1e} | "
            f"{verdict} | {s['worst_excess_pct']:+.3f} | {s['damage']} | "
            f"{100 * s['success'] / s['n']:.0f} % |"
        )
    lines += ["", *family_lines(rows), *miscalibration_lines(rows)]
    lines += ["", *safe_region_lines(safe_region(rows))]
    return "\n".join(lines) + "\n"


def family_of(row: dict[str, Any]) -> str:
    """The object family a trial drew: a bar is longer across the jaws than it is wide."""
    length, d = row.get("object_length_mm"), row.get("cube_diameter_mm")
    if length is None or d is None or not length > 1.01 * d:  # NaN or a cube
        return "cube"
    return "bar"


def family_lines(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The certified strata by object family (only when the design drew more than one)."""
    groups: dict[str, list] = {}
    for r in rows:
        if stratum_of(r["seed"]) in CERTIFIED:
            groups.setdefault(family_of(r), []).append(r)
    if len(groups) < 2:
        return []
    out = [
        "## By object family (certified strata)",
        "",
        "| family | trials | exceedances | rate [95 % CI] | worst excess (%) | damage | grasp |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, cell in sorted(groups.items()):
        s = _summary(cell)
        out.append(
            f"| {name} | {s['n']} | {s['exceed']} | {_fmt_rate(s)} | "
            f"{s['worst_excess_pct']:+.3f} | {s['damage']} | {100 * s['success'] / s['n']:.0f} % |"
        )
    return [*out, ""]


def miscalibration_lines(rows: Sequence[dict[str, Any]]) -> list[str]:
    mis = [r for r in rows if stratum_of(r["seed"]) == "miscalibration"]
    if not mis:
        return []
    out = [
        "## Miscalibration (outside the certificate)",
        "",
        "alpha excess = told alpha / true alpha x k_min / k (the certificate allows <= 1); "
        "told sigma = told / true noise.",
        "",
        "| alpha excess | told sigma | trials | exceedances | rate [95 % CI] | worst excess (%) |",
        "|---|---|---|---|---|---|",
    ]
    a_edges = (0.0, 1.0, 1.25, 1.5, 2.0, math.inf)
    s_edges = (0.0, 0.75, 1.0 + 1e-9)
    for a0, a1 in zip(a_edges[:-1], a_edges[1:], strict=True):
        for s0, s1 in zip(s_edges[:-1], s_edges[1:], strict=True):
            cell = [
                r
                for r in mis
                if a0 < alpha_excess(r) <= a1 and s0 < float(r["told_sigma_factor"]) <= s1
            ]
            if cell:
                s = _summary(cell)
                out.append(
                    f"| ({a0:g}, {a1:g}] | ({s0:g}, {min(s1, 1.0):g}] | {s['n']} | {s['exceed']} | "
                    f"{_fmt_rate(s)} | {s['worst_excess_pct']:+.3f} |"
                )
    return out


# A cell of one or two trials is decided by a single lucky draw (the one-sided 95 % upper
# bound of a 0-of-n rate is 95 % at n = 1 and 78 % at n = 2): it is never called safe.
MIN_CELL_TRIALS = 3


def safe_region(rows: Sequence[dict[str, Any]], min_success: float = 0.95) -> list[dict[str, Any]]:
    """Per (closing speed, epsilon bin) of the certified strata: trials, exceedances, damage,
    grasp success, and whether the cell is safe (none exceeded, none damaged, grasp success at
    least min_success, at least MIN_CELL_TRIALS trials, and the bin starts below the trials'
    damage strain: above it the certificate, which bounds the strain by epsilon, no longer
    keeps the object whole)."""
    cells: dict[tuple[float, float], list] = {}
    for r in rows:
        if stratum_of(r["seed"]) not in CERTIFIED:
            continue
        eps_bin = math.floor(float(r["epsilon_pct"]) / EPS_BIN_PCT) * EPS_BIN_PCT
        cells.setdefault((float(r["v_close_mm_s"]), round(eps_bin, 4)), []).append(r)
    out = []
    for (v, e0), cell in sorted(cells.items()):
        s = _summary(cell)
        success = s["success"] / s["n"]
        damage_pct = min(float(r.get("damage_strain_pct", math.inf)) for r in cell)
        ok = s["exceed"] == 0 and s["damage"] == 0 and success >= min_success
        out.append(
            {
                "v_close_mm_s": v,
                "epsilon_pct": (e0, e0 + EPS_BIN_PCT),
                "n": s["n"],
                "exceed": s["exceed"],
                "damage": s["damage"],
                "success": success,
                "damage_strain_pct": damage_pct,
                "safe": ok and e0 < damage_pct and s["n"] >= MIN_CELL_TRIALS,
            }
        )
    return out


def safe_region_lines(region: list[dict[str, Any]]) -> list[str]:
    out = [
        "## Safe epsilon / closing speed (certified strata)",
        "",
        "Safe: no exceedance, no damage, grasp success >= 95 % among the cell's trials, "
        f"epsilon below the damage strain, and at least {MIN_CELL_TRIALS} trials (few trials "
        "per cell make this a screen, not a certificate: see n).",
        "",
        "| v_close (mm/s) | epsilon (%) | trials | exceedances | damage | grasp | safe |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in region:
        e0, e1 = c["epsilon_pct"]
        out.append(
            f"| {c['v_close_mm_s']:g} | [{e0:.2f}, {e1:.2f}) | {c['n']} | {c['exceed']} | "
            f"{c['damage']} | {100 * c['success']:.0f} % | {'yes' if c['safe'] else 'no'} |"
        )
    return out


def robustness_png(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Where exceedances and damage occur: k / k_min against epsilon over its floor (certified
    strata), D against closing speed, and the miscalibration axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cert = [r for r in rows if stratum_of(r["seed"]) in CERTIFIED]
    mis = [r for r in rows if stratum_of(r["seed"]) == "miscalibration"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))

    def scatter(ax, pts, x, y, title, xlabel, ylabel):
        kinds = (
            ("held", "tab:blue", "o", 8, lambda r: not exceeded(r) and not r["damage"]),
            ("damage", "tab:orange", "s", 18, lambda r: r["damage"] and not exceeded(r)),
            ("exceeded", "tab:red", "x", 30, exceeded),
        )
        for label, color, marker, size, keep in kinds:
            sel = [r for r in pts if keep(r)]
            xs, ys = [x(r) for r in sel], [y(r) for r in sel]
            ax.scatter(xs, ys, s=size, c=color, marker=marker, label=f"{label} ({len(sel)})")
        ax.set(title=title, xlabel=xlabel, ylabel=ylabel)
        ax.legend(fontsize=8)

    floor = lambda r: float(r.get("certified_floor_pct") or np.nan)  # noqa: E731
    scatter(
        axes[0],
        cert,
        lambda r: float(r["k_n_per_m"]) / float(r["k_min_n_per_m"]),
        lambda r: float(r["epsilon_pct"]) - floor(r),
        f"certified strata ({len(cert)} trials)",
        "k / k_min",
        "epsilon - certified floor (%)",
    )
    scatter(
        axes[1],
        cert,
        lambda r: float(r["v_close_mm_s"]),
        lambda r: float(r["diameter_mm"]),
        "certified strata",
        "closing speed (mm/s)",
        "D (mm)",
    )
    scatter(
        axes[2],
        mis,
        alpha_excess,
        lambda r: float(r["told_sigma_factor"]),
        f"miscalibration ({len(mis)} trials)",
        "alpha excess (told alpha k_min / (true alpha k))",
        "told sigma / true sigma",
    )
    axes[2].axvline(1.0, color="k", ls="--", lw=0.8)
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)


__all__ = [
    "EPS_BIN_PCT",
    "alpha_excess",
    "by_stratum",
    "digest_lines",
    "exceeded",
    "interval",
    "robustness_markdown",
    "robustness_png",
    "safe_region",
]
