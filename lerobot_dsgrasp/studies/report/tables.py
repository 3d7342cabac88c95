"""The paper's Tables 1 and 2, the per-cell details, the results CSV and the terminal digest."""

from __future__ import annotations

import csv
import math
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .cells import Cell, Setting, aggregate, nanmean, setting_of
from .files import replacing


def _pct(x: float) -> str:
    return "–" if not math.isfinite(x) else f"{x:.0f}"


def _speed_groups(cells: dict[tuple[Setting, float], Cell]) -> dict[tuple, list]:
    """Tables are per closing-speed configuration; most sweeps have exactly one."""
    groups: dict[tuple, list] = defaultdict(list)
    for setting, k in cells:
        groups[(setting.v_close_mm_s, setting.v_persist_mm_s)].append((setting, k))
    return groups


def table1_markdown(rows: Sequence[dict[str, Any]], k_n_per_m: float = 4000.0) -> str:
    """Paper Table 1: per method at one stiffness, F at closing exit, grasp and damage."""
    cells = {key: c for key, c in aggregate(rows).items() if key[1] == float(k_n_per_m)}
    if not cells:
        return f"_No trials at k = {k_n_per_m:g} N/m: Table 1 needs that stiffness._\n"
    settings = sorted({s for s, _ in cells}, key=lambda s: s.sort_key)
    with_speed = (
        len({(s.v_close_mm_s, s.v_persist_mm_s) for s in settings if s.method == "strain"}) > 1
    )
    n_seeds = sorted({c.n for c in cells.values()})
    lines = [
        f"Table 1: k = {k_n_per_m:g} N/m, {'/'.join(map(str, n_seeds))} trials per row. "
        "F = mean true grip force at the end of closing; damage = r_hook > 1.5 % for >= 5 ticks.",
        "",
        "| Method | F at term. | Grasp | Damage |",
        "|---|---|---|---|",
    ]
    for s in settings:
        c = cells[(s, float(k_n_per_m))]
        label, grasp, damage = (
            s.label(with_speed),
            f"{_pct(c.grasp_pct)} %",
            f"{_pct(c.damage_pct)} %",
        )
        if c.clean:
            label, grasp, damage = f"**{label}**", f"**{grasp}**", f"**{damage}**"
        lines.append(f"| {label} | {c.grip_force_n:.1f} N | {grasp} | {damage} |")
    return "\n".join(lines) + "\n"


def table2_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Paper Table 2: grasp / damage (%) for every method row and every k column."""
    cells = aggregate(rows)
    if not cells:
        return "_No trials._\n"
    out = []
    for (v, vp), keys in sorted(
        _speed_groups(cells).items(), key=lambda kv: (kv[0][0], kv[0][1] or -1)
    ):
        ks = sorted({k for _, k in keys})
        settings = sorted({s for s, _ in keys}, key=lambda s: s.sort_key)
        n_clean = sum(
            cells[(s, k)].clean
            for s in settings
            if s.method == "strain"
            for k in ks
            if (s, k) in cells
        )
        n_prop = sum(1 for s in settings if s.method == "strain" for k in ks if (s, k) in cells)
        n_trials = sum(cells[key].n for key in keys)
        speed = f"v_close = {v:g} mm/s" + ("" if vp is None else f", v_persist = {vp:g} mm/s")
        out.append(
            f"Table 2: grasp / damage (%), {n_trials} trials, {speed}. "
            f"Bold = clean corner (100 / 0); **{n_clean} of {n_prop} proposed cells** hit it."
        )
        out.append("")
        out.append("| Method | " + " | ".join(f"k = {k:g}" for k in ks) + " |")
        out.append("|---|" + "---|" * len(ks))
        for s in settings:
            parts = []
            for k in ks:
                c = cells.get((s, k))
                if c is None:
                    parts.append("")
                    continue
                text = f"{_pct(c.grasp_pct)} / {_pct(c.damage_pct)}"
                parts.append(f"**{text}**" if c.clean else text)
            out.append(f"| {s.label()} | " + " | ".join(parts) + " |")
        out.append("")
    return "\n".join(out)


def details_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Everything per cell that the paper's tables leave out (n, timeouts, strains)."""
    cells = aggregate(rows)
    lines = [
        "| Method | k (N/m) | n | grasp % | damage % | timeout % | F end of closing (N) | "
        "strain at stop mean / median / std (%) | carried strain (%) | over eps % |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (s, k), c in sorted(cells.items(), key=lambda kv: (kv[0][0].sort_key, kv[0][1])):
        over = "" if not math.isfinite(c.over_bound_pct) else f"{c.over_bound_pct:.0f}"
        lines.append(
            f"| {s.label(True)} | {k:g} | {c.n} | {_pct(c.grasp_pct)} | {_pct(c.damage_pct)} | "
            f"{_pct(c.timeout_pct)} | {c.grip_force_n:.2f} | {c.strain_at_stop_pct:.3f} / "
            f"{c.strain_at_stop_median_pct:.3f} / {c.strain_at_stop_std_pct:.3f} | "
            f"{c.carried_strain_pct:.3f} | {over} |"
        )
    return "\n".join(lines) + "\n"


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    fieldnames: list[str] = []
    for r in rows:
        for k in r:
            if k not in fieldnames:
                fieldnames.append(k)
    with replacing(path) as tmp, tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fieldnames)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in fieldnames})
    return path


def digest_lines(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Per method row pooled over k: the shortest useful summary for a terminal."""
    by_setting: dict[Setting, list[dict]] = defaultdict(list)
    for r in rows:
        by_setting[setting_of(r)].append(r)
    multi_speed = len({(s.v_close_mm_s, s.v_persist_mm_s) for s in by_setting}) > 1
    lines = []
    for s in sorted(by_setting, key=lambda s: s.sort_key):
        rs = by_setting[s]
        g = 100 * np.mean([bool(r["success"]) for r in rs])
        d = 100 * np.mean([bool(r["damage"]) for r in rs])
        st = nanmean([r["strain_at_stop_pct"] for r in rs])
        lines.append(
            f"  {s.label(multi_speed):<48} n={len(rs):<4} grasp {g:5.1f} %  "
            f"damage {d:5.1f} %  strain at stop {st:.3f} %"
        )
    return lines
