"""Tables and figures of a sweep's results folder (paper Tables 1, 2 and figures of 5.1, 6.3).

Everything here works on plain result rows (dicts of `TrialResult.as_row()` plus the sweep's
key), so it is tested on hand-made rows and reused on any finished folder.
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from lerobot_dsgrasp.sim.sweep import SweepConfig

METHOD_ORDER = {"strain": 0, "fixed_high": 1, "fixed_low": 2}


# ---------------------------------------------------------------------------------- cells


@dataclass(frozen=True)
class Setting:
    """What a table row stands for: a method, and for the strain law its bound and speeds."""

    method: str
    epsilon_pct: float | None
    v_close_mm_s: float
    v_persist_mm_s: float | None

    @property
    def sort_key(self) -> tuple:
        return (
            METHOD_ORDER.get(self.method, 9),
            self.epsilon_pct or 0.0,
            self.v_close_mm_s,
            -1.0 if self.v_persist_mm_s is None else self.v_persist_mm_s,
        )

    def label(self, with_speed: bool = False) -> str:
        if self.method == "strain":
            text = f"Proposed (ε = {fmt_eps(self.epsilon_pct)} %)"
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
    )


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


def _nanmean(values: Sequence[float]) -> float:
    a = np.asarray([np.nan if v is None else v for v in values], dtype=float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else float("nan")


def aggregate(rows: Iterable[dict[str, Any]]) -> dict[tuple[Setting, float], Cell]:
    groups: dict[tuple[Setting, float], list[dict]] = defaultdict(list)
    for r in rows:
        groups[(setting_of(r), float(r["k_n_per_m"]))].append(r)
    cells = {}
    for key, rs in groups.items():
        strain = np.array([_f(r["strain_at_stop_pct"]) for r in rs])
        finite = strain[np.isfinite(strain)]
        setting = key[0]
        over = float("nan")
        if setting.method == "strain":
            over = 100.0 * float(
                np.mean([_f(r["strain_at_stop_pct"]) > setting.epsilon_pct for r in rs])
            )
        cells[key] = Cell(
            n=len(rs),
            grasp_pct=100.0 * float(np.mean([bool(r["success"]) for r in rs])),
            damage_pct=100.0 * float(np.mean([bool(r["damage"]) for r in rs])),
            timeout_pct=100.0 * float(np.mean([bool(r["timeout"]) for r in rs])),
            grip_force_n=_nanmean([r["grip_force_n"] for r in rs]),
            strain_at_stop_pct=float(finite.mean()) if finite.size else float("nan"),
            strain_at_stop_median_pct=float(np.median(finite)) if finite.size else float("nan"),
            strain_at_stop_std_pct=float(finite.std()) if finite.size else float("nan"),
            carried_strain_pct=_nanmean([r["carried_strain_pct"] for r in rs]),
            over_bound_pct=over,
        )
    return cells


def _f(v: Any) -> float:
    return float("nan") if v is None else float(v)


def _pct(x: float) -> str:
    return "–" if not math.isfinite(x) else f"{x:.0f}"


def _speed_groups(cells: dict[tuple[Setting, float], Cell]) -> dict[tuple, list]:
    """Tables are per closing-speed configuration; most sweeps have exactly one."""
    groups: dict[tuple, list] = defaultdict(list)
    for setting, k in cells:
        groups[(setting.v_close_mm_s, setting.v_persist_mm_s)].append((setting, k))
    return groups


# --------------------------------------------------------------------------------- tables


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


def bound_exceedance(rows: Sequence[dict[str, Any]], eps_min_pct: float = 0.7) -> dict[str, Any]:
    """Paper 6.1: share of strain trials at eps >= eps_min whose settled strain exceeded eps,
    over all of them and over the certified ones only (eps at or above the detection floor of
    the controller's stiffness range: the trial's `below_floor` is False)."""
    sel = [r for r in rows if r["method"] == "strain" and float(r["epsilon_pct"]) >= eps_min_pct]

    def over(r: dict) -> bool:
        return _f(r["strain_at_stop_pct"]) > float(r["epsilon_pct"])

    def excess(rs: list[dict]) -> float:
        return max(
            (_f(r["strain_at_stop_pct"]) - float(r["epsilon_pct"]) for r in rs),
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


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    fieldnames: list[str] = []
    for r in rows:
        for k in r:
            if k not in fieldnames:
                fieldnames.append(k)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fieldnames)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in fieldnames})
    return path


# -------------------------------------------------------------------------------- figures


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def heatmap_png(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Grasp and damage rate over (method row, k column), annotated cell by cell."""
    plt = _plt()
    cells = aggregate(rows)
    settings = sorted({s for s, _ in cells}, key=lambda s: s.sort_key)
    ks = sorted({k for _, k in cells})
    with_speed = len({(s.v_close_mm_s, s.v_persist_mm_s) for s in settings}) > 1
    grasp = np.full((len(settings), len(ks)), np.nan)
    damage = np.full_like(grasp, np.nan)
    for i, s in enumerate(settings):
        for j, k in enumerate(ks):
            if (s, k) in cells:
                grasp[i, j] = cells[(s, k)].grasp_pct
                damage[i, j] = cells[(s, k)].damage_pct
    fig, axes = plt.subplots(1, 2, figsize=(12, 0.5 * len(settings) + 2.2), sharey=True)
    for ax, data, title, cmap in (
        (axes[0], grasp, "grasp success (%)", "Greens"),
        (axes[1], damage, "damage (%)", "Reds"),
    ):
        im = ax.imshow(data, vmin=0, vmax=100, cmap=cmap, aspect="auto")
        ax.set_xticks(range(len(ks)), [f"{k:g}" for k in ks])
        ax.set_yticks(range(len(settings)), [s.label(with_speed) for s in settings])
        ax.set_xlabel("k (N/m)")
        ax.set_title(title)
        for i in range(len(settings)):
            for j in range(len(ks)):
                if np.isfinite(data[i, j]):
                    ax.text(
                        j,
                        i,
                        f"{data[i, j]:.0f}",
                        ha="center",
                        va="center",
                        color="white" if data[i, j] > 60 else "black",
                        fontsize=9,
                    )
        fig.colorbar(im, ax=ax, fraction=0.046)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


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
        s = _f(r["strain_at_stop_pct"])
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
    d_mm = _nanmean([r.get("cube_diameter_mm") or r.get("diameter_mm") for r in strain_rows])
    k = _nanmean([r["k_n_per_m"] for r in strain_rows])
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


def floor_png(
    rows: Sequence[dict[str, Any]], path: Path, reference: tuple[float, float, str] | None = None
) -> Path:
    """Paper Fig. floor-speed: strain at stop vs closing speed, mean +- std, with the fit."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    fits = {f.v_persist_mm_s: f for f in floor_fits(rows)}
    series: dict[float | None, dict[float, list[float]]] = defaultdict(lambda: defaultdict(list))
    eps_values = set()
    for r in rows:
        if r["method"] == "strain" and math.isfinite(_f(r["strain_at_stop_pct"])):
            series[r.get("v_persist_mm_s")][float(r["v_close_mm_s"])].append(
                float(r["strain_at_stop_pct"])
            )
            eps_values.add(float(r["epsilon_pct"]))
    for idx, (vp, by_v) in enumerate(
        sorted(series.items(), key=lambda kv: -1 if kv[0] is None else kv[0])
    ):
        v = np.array(sorted(by_v))
        m = np.array([np.mean(by_v[x]) for x in v])
        sd = np.array([np.std(by_v[x]) for x in v])
        color = f"C{idx}"
        tag = "refinement off" if vp is None else f"v_persist = {vp:g} mm/s"
        ax.errorbar(v, m, yerr=sd, fmt="o", color=color, capsize=3, label=f"measured, {tag}")
        if vp in fits:
            f = fits[vp]
            xs = np.linspace(0, v.max(), 50)
            ax.plot(
                xs,
                f.intercept_pct + f.slope_pct_per_mm_s * xs,
                "-",
                color=color,
                label=f"fit {f.intercept_pct:.3f} % + {f.slope_pct_per_mm_s:.4f} %·v",
            )
        try:
            a = analytic_floor_fit(rows, vp, list(by_v))
        except (ImportError, ValueError, KeyError):
            continue  # rows without an effort preset the sim knows: no analytic line
        xs = np.linspace(0, v.max(), 50)
        ax.plot(
            xs,
            a.intercept_pct + a.slope_pct_per_mm_s * xs,
            "--",
            color=color,
            lw=1,
            label=f"analytic floor (noise-free bound) {a.intercept_pct:.3f} % + "
            f"{a.slope_pct_per_mm_s:.4f} %·v",
        )
    if reference is not None:
        a, b, label = reference
        xs = np.linspace(0, max(float(r["v_close_mm_s"]) for r in rows), 50)
        ax.plot(xs, a + b * xs, "-.", color="0.5", lw=1, label=label)
    for eps in sorted(eps_values):
        ax.axhline(eps, color="k", ls=":", lw=1, label=f"bound ε = {fmt_eps(eps)} %")
    ax.set_xlabel("closing speed v_close (mm/s)")
    ax.set_ylabel("settled strain at stop (%)")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    ax.set_title("detection floor vs closing speed")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def bound_table(rows: Sequence[dict[str, Any]]) -> list[dict[str, float]]:
    """Measured settled strain per (eps, k) beside the equality case eps * k_min / k."""
    groups: dict[tuple[float, float, float], list[float]] = defaultdict(list)
    for r in rows:
        if r["method"] == "strain":
            groups[
                (float(r["epsilon_pct"]), float(r["k_n_per_m"]), float(r["k_min_n_per_m"]))
            ].append(_f(r["strain_at_stop_pct"]))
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


def bound_png(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Paper Fig. bound-data: measured mean true strain vs k (solid) against eps k_min / k."""
    plt = _plt()
    table = bound_table(rows)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for idx, eps in enumerate(sorted({b["epsilon_pct"] for b in table})):
        bs = [b for b in table if b["epsilon_pct"] == eps]
        k = np.array([b["k_n_per_m"] for b in bs])
        color = f"C{idx}"
        ax.plot(
            k,
            [b["measured_mean_pct"] for b in bs],
            "o-",
            color=color,
            label=f"measured, ε = {fmt_eps(eps)} %",
        )
        kk = np.linspace(k.min(), k.max(), 100)
        ax.plot(
            kk,
            eps * bs[0]["k_min_n_per_m"] / kk,
            "--",
            color=color,
            label=f"ε·k_min/k, ε = {fmt_eps(eps)} %",
        )
        ax.axhline(eps, color=color, ls=":", lw=0.8)
    ax.set_xlabel("object stiffness k (N/m)")
    ax.set_ylabel("settled true strain at stop (%)")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    ax.set_title("certified bound: measured vs predicted (dotted: ε)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# Trace keys in the order we try them; the trial module documents its own names.
_TRUE_STRAIN_KEYS = ("true_strain_pct", "true_strain", "r_hook_pct", "r_hook")
_HAT_STRAIN_KEYS = ("strain_hat_pct", "strain_hat", "r_hat_pct", "r_hat")


def _as_pct(trace: dict[str, np.ndarray], names: Sequence[str]) -> tuple[str, np.ndarray] | None:
    for n in names:
        if n in trace:
            a = np.asarray(trace[n], dtype=float)
            return n, (a if n.endswith("_pct") else 100.0 * a)
    return None


SEGMENT_NAMES = ("closing", "hold", "lift", "top hold")  # the trial's trace["segment"] codes


def trace_png(trace: dict[str, np.ndarray], row: dict[str, Any], path: Path) -> Path:
    """One trial per tick: true and estimated strain against eps and the damage line (top),
    effort and jaw gap (bottom), protocol segments shaded, contact latch marked."""
    plt = _plt()
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    n = len(next(iter(trace.values())))
    if "t_s" in trace and n > 1:
        t = np.asarray(trace["t_s"], dtype=float)
        xlabel, per_tick = "time from start of closing (s)", float(t[1] - t[0])
    else:
        t, xlabel, per_tick = np.arange(n, dtype=float), "control tick", 1.0
    for names, style, label in (
        (_TRUE_STRAIN_KEYS, "-", "true strain r_hook"),
        (_HAT_STRAIN_KEYS, "--", "estimate r_hat"),
    ):
        got = _as_pct(trace, names)
        if got is not None:
            ax.plot(t[: len(got[1])], got[1], style, label=label)
    if row.get("method") == "strain":
        ax.axhline(float(row["epsilon_pct"]), color="k", ls=":", label="ε")
    ax.axhline(float(row.get("damage_strain_pct", 1.5)), color="r", ls=":", label="damage line")
    contact = row.get("contact_tick")
    for a in (ax, ax2):
        if contact is not None and contact >= 0:
            a.axvline(
                contact * per_tick, color="g", lw=0.8, label="contact latch" if a is ax else None
            )
        if "segment" in trace:
            seg = np.asarray(trace["segment"])
            for code in np.unique(seg)[1::2]:  # shade every other segment
                idx = np.flatnonzero(seg == code)
                a.axvspan(t[idx[0]], t[idx[-1]], color="0.92", zorder=0)
    ax.set_ylabel("strain (%)")
    ax.legend(fontsize=8, loc="upper left")
    if "effort" in trace:
        ax2.plot(t[: len(trace["effort"])], trace["effort"], color="C2", label="effort")
        ax2.set_ylabel("effort (sensor units)")
    gap = trace.get("gap_mm")
    if gap is None and "gap_m" in trace:
        gap = 1e3 * np.asarray(trace["gap_m"], dtype=float)
    if gap is not None:
        twin = ax2.twinx()
        twin.plot(t[: len(gap)], gap, color="C4", label="jaw gap")
        twin.set_ylabel("jaw gap (mm)")
        twin.legend(fontsize=8, loc="lower right")
    ax2.set_xlabel(
        xlabel + ("; shaded: " + ", ".join(SEGMENT_NAMES[1::2]) if "segment" in trace else "")
    )
    if ax2.get_legend_handles_labels()[0]:
        ax2.legend(fontsize=8, loc="upper left")
    what = report_label(row)
    ax.set_title(
        f"{what}, k = {float(row.get('k_n_per_m', 0)):g} N/m, seed {row.get('seed')}: "
        f"success={row.get('success')}, damage={row.get('damage')}",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def report_label(row: dict[str, Any]) -> str:
    try:
        return setting_of(row).label()
    except (KeyError, TypeError, ValueError):
        return str(row.get("method"))


# --------------------------------------------------------------------------------- driver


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
            from lerobot_dsgrasp.sim import paper_reference as ref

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
        from lerobot_dsgrasp.sim import paper_reference

        files.append(
            _write(
                out_dir / "comparison.md",
                paper_reference.comparison_markdown(rows, cfg.headline_k_n_per_m),
            )
        )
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


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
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
        st = _nanmean([r["strain_at_stop_pct"] for r in rs])
        lines.append(
            f"  {s.label(multi_speed):<48} n={len(rs):<4} grasp {g:5.1f} %  "
            f"damage {d:5.1f} %  strain at stop {st:.3f} %"
        )
    return lines
