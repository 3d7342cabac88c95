"""The trial CSV of a hardware session (one `TrialRecord` per row, appended as each trial
ends) and its summary in the layout of the paper's Table 3."""

from __future__ import annotations

import csv
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class TrialRecord:
    method: str
    object: str
    seed: int
    controller: str
    epsilon_pct: float
    success: bool
    damage_score: int
    damaged: bool
    timeout: bool
    contact_tick: int  # ticks since the close began (-1: never)
    commit_tick: int
    closing_ticks: int  # ticks outside warm-up before the commit (or the timeout)
    grip_effort: float  # mean F_hat over the 20-tick hold, effort units (Table 3's F_hat)
    grip_force_n: float
    top_min_effort: float  # min F_hat over the top hold, effort units (vs the slip floor)
    peak_r_hat_pct: float  # max r_hat from the contact latch on
    settled_r_hat_pct: float  # median r_hat over the last 10 hold ticks
    true_peak_pct: float  # simulation only, else NaN
    true_settled_pct: float
    score_source: str  # "operator" | "simulation"
    episode_index: int  # in the recorded dataset, -1 without one
    started_at: str
    # why the controller aborted the close (control.FaultCode; 0: it did not), budget law
    fault_code: int = 0

    @classmethod
    def columns(cls) -> list[str]:
        return [f.name for f in dataclasses.fields(cls)]

    @property
    def key(self) -> tuple[str, str, int]:
        return (self.method, self.object, self.seed)


# -- the CSV ----------------------------------------------------------------------------------
def read_records(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames and reader.fieldnames != TrialRecord.columns():
            raise ValueError(
                f"{path} has columns {reader.fieldnames}, not a dsgrasp-trial CSV of this "
                f"version (expected {TrialRecord.columns()}); choose another --csv_path"
            )
        rows = list(reader)
    for i, row in enumerate(rows, start=2):
        if None in row or None in row.values():
            raise ValueError(
                f"{path} line {i} has {sum(v is not None for v in row.values())} of "
                f"{len(TrialRecord.columns())} fields (a session killed while writing it?); "
                "delete that line to resume, its trial runs again"
            )
    return rows


def done_keys(rows: list[dict]) -> set[tuple[str, str, int]]:
    return {(r["method"], r["object"], int(r["seed"])) for r in rows}


def append_record(path: Path, rec: TrialRecord) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    new = not path.is_file() or path.stat().st_size == 0
    with path.open("a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=TrialRecord.columns())
        if new:
            writer.writeheader()
        writer.writerow(dataclasses.asdict(rec))
        fh.flush()


# -- Table 3 ----------------------------------------------------------------------------------
def _truthy(v) -> bool:
    return str(v).strip().lower() in ("1", "true", "yes")


def summary_rows(rows: list[dict], methods: list[str], objects: list[str]) -> list[dict]:
    """Grasp, damage, timeout (%) and mean F_hat (effort units) per (method, object)."""
    out = []
    for m in methods:
        for o in objects:
            cell = [r for r in rows if r["method"] == m and r["object"] == o]
            if not cell:
                continue
            n = len(cell)
            out.append(
                {
                    "method": m,
                    "object": o,
                    "n": n,
                    "grasp_pct": 100.0 * sum(_truthy(r["success"]) for r in cell) / n,
                    "damage_pct": 100.0 * sum(_truthy(r["damaged"]) for r in cell) / n,
                    "timeout_pct": 100.0 * sum(_truthy(r["timeout"]) for r in cell) / n,
                    "mean_f_hat": float(np.mean([float(r["grip_effort"]) for r in cell])),
                }
            )
    return out


def table3(rows: list[dict], methods: list[str], objects: list[str]) -> str:
    """The summary in the layout of the paper's Table 3."""
    lines = [
        f"{'Method':<22}{'Object':<10}{'n':>3}{'Grasp':>8}{'Damage':>8}{'Timeout':>9}"
        f"{'Mean F_hat':>12}"
    ]
    prev = None
    for s in summary_rows(rows, methods, objects):
        if prev is not None and s["method"] != prev:
            lines.append("")
        prev = s["method"]
        lines.append(
            f"{_method_title(s['method']):<22}{s['object']:<10}{s['n']:>3}"
            f"{s['grasp_pct']:>7.0f}%{s['damage_pct']:>7.0f}%{s['timeout_pct']:>8.0f}%"
            f"{s['mean_f_hat']:>12.3g}"
        )
    return "\n".join(lines)


def _method_title(label: str) -> str:
    if label.startswith("strain@"):
        return f"Proposed (eps={label.split('@')[1]}%)"
    return {"fixed_low": "Fixed-low", "fixed_high": "Fixed-high"}.get(label, label)
