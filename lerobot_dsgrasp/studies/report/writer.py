"""Write every report a sweep asks for into its results folder."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from lerobot_dsgrasp.studies import paper_reference as ref

from .comparison import comparison_markdown
from .figures import bound_png, floor_png, heatmap_png, trace_png
from .files import write_text
from .floor import bound_markdown, floor_fit_markdown, floor_fits
from .realistic import realistic_markdown
from .realistic_figures import grasp_damage_png, pareto_png
from .robustness import robustness_markdown, robustness_png
from .tables import details_markdown, table1_markdown, table2_markdown

if TYPE_CHECKING:
    from lerobot_dsgrasp.studies.config import SweepConfig


def write_reports(
    cfg: SweepConfig, rows: Sequence[dict[str, Any]], out_dir: Path, trace_dir: Path
) -> list[Path]:
    """Write every report the sweep asks for; returns the files written."""
    files: list[Path] = []
    wanted = set(cfg.reports)
    if "table1" in wanted:
        files.append(_write(out_dir / "table1.md", table1_markdown(rows, cfg.headline_k_n_per_m)))
    if "table2" in wanted:
        files.append(_write(out_dir / "table2.md", table2_markdown(rows)))
    if "heatmap" in wanted:
        files.append(heatmap_png(rows, out_dir / "grid_heatmap.png"))
    if "floor" in wanted:
        fits = floor_fits(rows)
        reference = None
        if "comparison" in wanted:
            reference = (
                ref.FLOOR_INTERCEPT_PCT,
                ref.FLOOR_SLOPE_PCT_PER_MM_S,
                f"paper's fit {ref.FLOOR_INTERCEPT_PCT:.2f} % + "
                f"{ref.FLOOR_SLOPE_PCT_PER_MM_S:.3f} %·v (k = 1e4, ε = 0.7 %)",
            )
        files.append(floor_png(rows, out_dir / "floor_vs_speed.png", reference))
        files.append(_write(out_dir / "floor_fit.md", floor_fit_markdown(rows, fits)))
        files.append(
            _write(out_dir / "floor_fit.json", json.dumps([f.__dict__ for f in fits], indent=2))
        )
    if "bound" in wanted:
        files.append(bound_png(rows, out_dir / "bound_profile.png"))
        files.append(_write(out_dir / "bound.md", bound_markdown(rows)))
    if "comparison" in wanted:
        files.append(
            _write(
                out_dir / "comparison.md",
                comparison_markdown(rows, cfg.headline_k_n_per_m),
            )
        )
    if "robustness" in wanted:
        files.append(_write(out_dir / "robustness.md", robustness_markdown(rows, cfg.trial.risk)))
        files.append(robustness_png(rows, out_dir / "robustness.png"))
    if "realistic" in wanted:
        joined, missing = joined_rows(cfg)
        everything = [*rows, *joined]
        note = "".join(f"\n_Not joined (no trials.jsonl): {d}_\n" for d in missing)
        files.append(_write(out_dir / "realistic.md", realistic_markdown(everything) + note))
        files.append(grasp_damage_png(everything, out_dir / "grasp_vs_damage.png"))
        files.append(pareto_png(everything, out_dir / "pareto_eps.png"))
    files.append(_write(out_dir / "details.md", details_markdown(rows)))
    if "traces" in wanted and trace_dir.exists():
        by_key = {r["key"]: r for r in rows}
        for p in sorted(trace_dir.glob("*.npz")):
            key = p.name.removesuffix(".npz")
            if key in by_key:
                with np.load(p) as z:
                    trace = {k: z[k] for k in z.files}
                files.append(trace_png(trace, by_key[key], out_dir / f"trace_{key}.png"))
    return files


def joined_rows(cfg: SweepConfig) -> tuple[list[dict[str, Any]], list[str]]:
    from lerobot_dsgrasp.studies.store import TRIALS_JSONL, iter_rows

    rows: list[dict[str, Any]] = []
    missing = []
    for d in cfg.join_dirs:
        if (Path(d) / TRIALS_JSONL).is_file():
            rows.extend(iter_rows(Path(d)))
        else:
            missing.append(d)
    return rows, missing


def _write(path: Path, text: str) -> Path:
    return write_text(path, text)
