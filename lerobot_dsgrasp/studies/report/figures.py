"""The sweep's figures: grid heatmap, floor vs speed, bound profile, per-trial traces (PNG)."""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .cells import aggregate, fmt_eps, report_label, to_float
from .files import save_figure
from .floor import analytic_floor_fit, bound_table, floor_fits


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
    return save_figure(fig, path, dpi=110)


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
        if r["method"] == "strain" and math.isfinite(to_float(r["strain_at_stop_pct"])):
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
    return save_figure(fig, path, dpi=110)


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
    return save_figure(fig, path, dpi=110)


# Trace keys in the order we try them; the trial module documents its own names.
_TRUE_STRAIN_KEYS = ("true_strain_pct", "true_strain", "r_hook_pct", "r_hook")
_HAT_STRAIN_KEYS = ("strain_hat_pct", "strain_hat", "r_hat_pct", "r_hat")


def _as_pct(trace: dict[str, np.ndarray], names: Sequence[str]) -> tuple[str, np.ndarray] | None:
    for n in names:
        if n in trace:
            a = np.asarray(trace[n], dtype=float)
            return n, (a if n.endswith("_pct") else 100.0 * a)
    return None


SEGMENT_NAMES = ("closing", "hold", "lift", "shake", "top hold")  # trace["segment"] codes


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
    return save_figure(fig, path, dpi=100)
