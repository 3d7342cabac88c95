"""The paper's simulation numbers (Tables 1 and 2, the floor fit), for side-by-side reports.

Copied by hand from sections 5.1 and 6.3 of the paper; a sweep's `comparison` report prints
ours next to these, cell by cell.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from lerobot_dsgrasp.sim import report

# Table 1 (k = 4000 N/m): method -> (F at closing exit N, grasp %, damage %).
TABLE1: dict[tuple[str, float | None], tuple[float, float, float]] = {
    ("strain", 0.7): (1.0, 100, 0),
    ("strain", 1.3): (1.0, 98, 0),
    ("strain", 1.4): (1.0, 100, 0),
    ("strain", 1.5): (1.2, 98, 0),
    ("strain", 2.0): (3.1, 100, 0),
    ("fixed_high", None): (11.4, 100, 100),
    ("fixed_low", None): (2.5, 68, 2),
}

TABLE2_K = (2000.0, 4000.0, 6000.0, 8000.0, 10000.0)
# Table 2: method row -> grasp / damage % per k in TABLE2_K.
TABLE2: dict[tuple[str, float | None], list[tuple[int, int]]] = {
    ("strain", 0.3): [(6, 0), (64, 0), (62, 0), (52, 0), (38, 0)],
    ("strain", 0.7): [(0, 0), (100, 0), (100, 0), (98, 0), (100, 0)],
    ("strain", 1.3): [(34, 0), (98, 0), (100, 0), (100, 0), (100, 0)],
    ("strain", 1.4): [(48, 0), (100, 0), (100, 0), (100, 0), (100, 0)],
    ("strain", 1.5): [(40, 6), (98, 0), (100, 0), (100, 0), (100, 0)],
    ("strain", 2.0): [(18, 76), (100, 0), (100, 0), (100, 0), (100, 0)],
    ("fixed_high", None): [(0, 100), (100, 100), (100, 100), (100, 100), (100, 96)],
    ("fixed_low", None): [(30, 70), (68, 2), (100, 0), (100, 0), (100, 0)],
}

# Fig. floor-speed (k = 1e4, eps = 0.7 %): settled strain = intercept + slope * v [mm/s].
FLOOR_INTERCEPT_PCT = 0.10
FLOOR_SLOPE_PCT_PER_MM_S = 0.093
# Section 5.1: settled strain at stop for eps <= 1.3 % across the grid.
FLOOR_RANGE_PCT = (0.35, 0.56)
# Section 6.1: measured true strain exceeded eps in this share of trials at eps >= 0.7 %.
OVER_BOUND_PCT = 0.8


def _row_key(s: report.Setting) -> tuple[str, float | None]:
    return (s.method, s.epsilon_pct)


def _gd(cell: report.Cell | None) -> str:
    return "–" if cell is None else f"{cell.grasp_pct:.0f} / {cell.damage_pct:.0f}"


def comparison_markdown(rows: Sequence[dict[str, Any]], k_headline: float = 4000.0) -> str:
    """Ours beside the paper's for Table 1, Table 2, the floor range and the bound exceedance."""
    cells = report.aggregate(rows)
    settings = sorted({s for s, _ in cells}, key=lambda s: s.sort_key)
    with_speed = len({(s.v_close_mm_s, s.v_persist_mm_s) for s in settings}) > 1
    out = ["### Table 1 (k = 4000 N/m): ours vs paper", "",
           "| Method | F ours | F paper | grasp ours | grasp paper | damage ours | damage paper |",
           "|---|---|---|---|---|---|---|"]
    for s in settings:
        c = cells.get((s, float(k_headline)))
        ref = TABLE1.get(_row_key(s))
        if c is None:
            continue
        rf, rg, rd = ("–", "–", "–") if ref is None else (f"{ref[0]:.1f} N", f"{ref[1]:.0f} %",
                                                         f"{ref[2]:.0f} %")
        out.append(f"| {s.label(with_speed)} | {c.grip_force_n:.1f} N | {rf} | "
                   f"{c.grasp_pct:.0f} % | {rg} | {c.damage_pct:.0f} % | {rd} |")
    out += ["", "### Table 2: grasp / damage (%), ours (paper)", "",
            "| Method | " + " | ".join(f"k = {k:g}" for k in TABLE2_K) + " |",
            "|---|" + "---|" * len(TABLE2_K)]
    diffs = []
    for s in settings:
        ref = TABLE2.get(_row_key(s))
        parts = []
        for j, k in enumerate(TABLE2_K):
            c = cells.get((s, k))
            paper = "–" if ref is None else f"{ref[j][0]} / {ref[j][1]}"
            parts.append(f"{_gd(c)} ({paper})")
            if c is not None and ref is not None:
                diffs.append((abs(c.grasp_pct - ref[j][0]), abs(c.damage_pct - ref[j][1])))
        out.append(f"| {s.label(with_speed)} | " + " | ".join(parts) + " |")
    if diffs:
        g = [d[0] for d in diffs]
        d = [d[1] for d in diffs]
        out += ["", f"Cells compared: {len(diffs)}; mean |Δgrasp| = {sum(g) / len(g):.1f} points "
                    f"(max {max(g):.0f}), mean |Δdamage| = {sum(d) / len(d):.1f} points "
                    f"(max {max(d):.0f})."]
    low = [c.strain_at_stop_pct for (s, _), c in cells.items()
           if s.method == "strain" and s.epsilon_pct <= 1.3 and math.isfinite(c.strain_at_stop_pct)]
    if low:
        out += ["", f"Settled strain at stop for ε <= 1.3 %, range of cell means: ours "
                    f"{min(low):.2f} – {max(low):.2f} %, paper {FLOOR_RANGE_PCT[0]:.2f} – "
                    f"{FLOOR_RANGE_PCT[1]:.2f} %."]
    ex = report.bound_exceedance(rows)
    if ex["n"]:
        ks = ", ".join(f"{k:g}" for k in ex["k_of_over"]) or "none"
        out += [f"Settled true strain above ε at ε >= 0.7 %: ours {ex['n_over']} of {ex['n']} "
                f"trials ({ex['over_pct']:.1f} %, at k = {ks}), paper {OVER_BOUND_PCT} % "
                "(all at k = k_min)."]
    fits = report.floor_fits(rows)
    for f in fits:
        out += [f"Floor fit, {f.text()}; paper {FLOOR_INTERCEPT_PCT:.2f} % + "
                f"{FLOOR_SLOPE_PCT_PER_MM_S:.3f} % per mm/s."]
    return "\n".join(out) + "\n"
