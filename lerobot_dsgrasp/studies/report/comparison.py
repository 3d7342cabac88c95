"""Ours beside the paper's: the sweep's `comparison` report (paper sections 5.1, 6.1, 6.3)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from lerobot_dsgrasp.studies.paper_reference import (
    FLOOR_INTERCEPT_PCT,
    FLOOR_RANGE_PCT,
    FLOOR_SLOPE_PCT_PER_MM_S,
    OVER_BOUND_PCT,
    PAPER_V_CLOSE_MM_S,
    TABLE1,
    TABLE2,
    TABLE2_K,
)

from .cells import Cell, Setting, aggregate
from .floor import bound_exceedance, floor_fits


def _row_key(s: Setting) -> tuple[str, float | None]:
    return (s.method, s.epsilon_pct)


def _gd(cell: Cell | None) -> str:
    return "–" if cell is None else f"{cell.grasp_pct:.0f} / {cell.damage_pct:.0f}"


def _at_operating_point(row: dict[str, Any]) -> bool:
    return float(row["v_close_mm_s"]) == PAPER_V_CLOSE_MM_S and (
        row["method"] != "strain" or row.get("v_persist_mm_s") is None
    )


def comparison_markdown(rows: Sequence[dict[str, Any]], k_headline: float = 4000.0) -> str:
    """Ours beside the paper's: Table 1, Table 2 (at the paper's operating point), the floor
    range, the bound exceedance, and the floor-vs-speed fit, each where the sweep has data."""
    op_rows = [r for r in rows if _at_operating_point(r)]
    cells = aggregate(op_rows)
    settings = sorted({s for s, _ in cells}, key=lambda s: s.sort_key)
    out: list[str] = []
    t1 = [(s, cells[(s, float(k_headline))]) for s in settings if (s, float(k_headline)) in cells]
    if t1:
        out += [
            f"### Table 1 (k = {k_headline:g} N/m, v = {PAPER_V_CLOSE_MM_S:g} mm/s): ours vs paper",
            "",
            "| Method | F ours | F paper | grasp ours | grasp paper | damage ours | damage paper |",
            "|---|---|---|---|---|---|---|",
        ]
        for s, c in t1:
            ref = TABLE1.get(_row_key(s))
            rf, rg, rd = (
                ("–", "–", "–")
                if ref is None
                else (f"{ref[0]:.1f} N", f"{ref[1]:.0f} %", f"{ref[2]:.0f} %")
            )
            out.append(
                f"| {s.label()} | {c.grip_force_n:.1f} N | {rf} | "
                f"{c.grasp_pct:.0f} % | {rg} | {c.damage_pct:.0f} % | {rd} |"
            )
        out.append("")
    if len({k for _, k in cells if k in TABLE2_K}) >= 2:
        out += [
            "### Table 2: grasp / damage (%), ours (paper)",
            "",
            "| Method | " + " | ".join(f"k = {k:g}" for k in TABLE2_K) + " |",
            "|---|" + "---|" * len(TABLE2_K),
        ]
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
            out.append(f"| {s.label()} | " + " | ".join(parts) + " |")
        if diffs:
            g = [d[0] for d in diffs]
            d = [d[1] for d in diffs]
            out += [
                "",
                f"Cells compared: {len(diffs)}; mean |Δgrasp| = {sum(g) / len(g):.1f} "
                f"points (max {max(g):.0f}), mean |Δdamage| = {sum(d) / len(d):.1f} "
                f"points (max {max(d):.0f}).",
            ]
        out.append("")
    low = [
        c.strain_at_stop_pct
        for (s, _), c in cells.items()
        if s.method == "strain" and s.epsilon_pct <= 1.3 and math.isfinite(c.strain_at_stop_pct)
    ]
    if low:
        out.append(
            f"- Settled strain at stop for ε <= 1.3 % (v = {PAPER_V_CLOSE_MM_S:g} mm/s), "
            f"range of cell means: ours {min(low):.2f} – {max(low):.2f} %, paper "
            f"{FLOOR_RANGE_PCT[0]:.2f} – {FLOOR_RANGE_PCT[1]:.2f} %."
        )
    ex = bound_exceedance(op_rows)
    if ex["n"]:
        ks = ", ".join(f"{k:g}" for k in ex["k_of_over"]) or "none"
        out.append(
            f"- Settled true strain above ε at ε >= 0.7 % (v = {PAPER_V_CLOSE_MM_S:g} "
            f"mm/s): ours {ex['n_over']} of {ex['n']} trials ({ex['over_pct']:.1f} %, "
            f"at k = {ks}), paper {OVER_BOUND_PCT} % (all at k = k_min)."
        )
        if ex["n_certified"]:
            kc = ", ".join(f"{k:g}" for k in ex["k_of_over_certified"]) or "none"
            worst = (
                ""
                if not ex["n_over_certified"]
                else f", by at most {ex['max_excess_certified_pct']:.2f} strain points"
            )
            out.append(
                f"  - of these, trials whose ε is at or above the detection floor of the "
                f"controller's range (certified): {ex['n_over_certified']} of "
                f"{ex['n_certified']} ({ex['over_certified_pct']:.1f} %) above ε, at k = "
                f"{kc}{worst}."
            )
    for f in floor_fits(rows):
        paper = (
            f"paper {FLOOR_INTERCEPT_PCT:.2f} % + {FLOOR_SLOPE_PCT_PER_MM_S:.3f} % per mm/s"
            if f.v_persist_mm_s is None
            else "the paper gives no fit for this series"
        )
        out.append(f"- Floor fit, {f.text()}; {paper}.")
    return "\n".join(out) + "\n"
