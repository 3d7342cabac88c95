"""The cells every table and figure is built from: result rows grouped by (setting, k).

Everything in `studies.report` works on plain result rows (dicts of `TrialResult.as_row()`
plus the sweep's key), so it is tested on hand-made rows and reused on any finished folder.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

METHOD_ORDER = {"strain": 0, "fixed_high": 1, "fixed_low": 2}


@dataclass(frozen=True)
class Setting:
    """What a table row stands for: a method, and for the strain law its bound and speeds."""

    method: str
    epsilon_pct: float | None
    v_close_mm_s: float
    v_persist_mm_s: float | None
    # the strain law's hold law; rows from before it existed ran the paper's law
    hold_law: str | None = None

    @property
    def sort_key(self) -> tuple:
        return (
            METHOD_ORDER.get(self.method, 9),
            0 if self.hold_law == "budget" else 1,
            self.epsilon_pct or 0.0,
            self.v_close_mm_s,
            -1.0 if self.v_persist_mm_s is None else self.v_persist_mm_s,
        )

    def label(self, with_speed: bool = False) -> str:
        if self.method == "strain":
            law = ", budget law" if self.hold_law == "budget" else ""
            text = f"Proposed (ε = {fmt_eps(self.epsilon_pct)} %{law})"
        elif self.method == "fixed_high":
            text = "Aggressive (fixed_high)"
        elif self.method == "fixed_low":
            text = "Gentle (stop on contact)"
        else:
            text = self.method
        if with_speed:
            text += f", v = {self.v_close_mm_s:g} mm/s"
            if self.method == "strain" and self.v_persist_mm_s is not None:
                text += f", v_persist = {self.v_persist_mm_s:g}"
        return text


def fmt_eps(eps: float) -> str:
    """0.7 -> "0.7", 2.0 -> "2.0" (the paper's spelling), 0.25 -> "0.25"."""
    return f"{eps:.1f}" if round(eps, 1) == eps else f"{eps:g}"


def setting_of(row: dict[str, Any]) -> Setting:
    strain = row["method"] == "strain"
    return Setting(
        method=row["method"],
        epsilon_pct=float(row["epsilon_pct"]) if strain else None,
        v_close_mm_s=float(row["v_close_mm_s"]),
        v_persist_mm_s=(
            None if not strain or row.get("v_persist_mm_s") is None else row["v_persist_mm_s"]
        ),
        hold_law=row.get("hold_law", "paper") if strain else None,
    )


def report_label(row: dict[str, Any]) -> str:
    try:
        return setting_of(row).label()
    except (KeyError, TypeError, ValueError):
        return str(row.get("method"))


@dataclass
class Cell:
    """Aggregate of the trials of one (setting, k)."""

    n: int
    grasp_pct: float
    damage_pct: float
    timeout_pct: float
    grip_force_n: float  # mean true force at the end of closing
    strain_at_stop_pct: float  # mean settled strain
    strain_at_stop_median_pct: float
    strain_at_stop_std_pct: float
    carried_strain_pct: float
    over_bound_pct: float  # strain trials whose settled true strain exceeded epsilon

    @property
    def clean(self) -> bool:
        """The paper's clean corner: every trial grasped, none damaged."""
        return self.grasp_pct == 100.0 and self.damage_pct == 0.0


def to_float(v: Any) -> float:
    """A row value as a float; None (a value that was not measured) is NaN."""
    return float("nan") if v is None else float(v)


def nanmean(values: Sequence[float]) -> float:
    """Mean of the finite values (None counts as missing); NaN if there are none."""
    a = np.asarray([np.nan if v is None else v for v in values], dtype=float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else float("nan")


def aggregate(rows: Iterable[dict[str, Any]]) -> dict[tuple[Setting, float], Cell]:
    groups: dict[tuple[Setting, float], list[dict]] = defaultdict(list)
    for r in rows:
        groups[(setting_of(r), float(r["k_n_per_m"]))].append(r)
    cells = {}
    for key, rs in groups.items():
        strain = np.array([to_float(r["strain_at_stop_pct"]) for r in rs])
        finite = strain[np.isfinite(strain)]
        setting = key[0]
        over = float("nan")
        if setting.method == "strain":
            over = 100.0 * float(
                np.mean([to_float(r["strain_at_stop_pct"]) > setting.epsilon_pct for r in rs])
            )
        cells[key] = Cell(
            n=len(rs),
            grasp_pct=100.0 * float(np.mean([bool(r["success"]) for r in rs])),
            damage_pct=100.0 * float(np.mean([bool(r["damage"]) for r in rs])),
            timeout_pct=100.0 * float(np.mean([bool(r["timeout"]) for r in rs])),
            grip_force_n=nanmean([r["grip_force_n"] for r in rs]),
            strain_at_stop_pct=float(finite.mean()) if finite.size else float("nan"),
            strain_at_stop_median_pct=float(np.median(finite)) if finite.size else float("nan"),
            strain_at_stop_std_pct=float(finite.std()) if finite.size else float("nan"),
            carried_strain_pct=nanmean([r["carried_strain_pct"] for r in rs]),
            over_bound_pct=over,
        )
    return cells
