"""Figures of the realistic preset: grasp-vs-damage curves per k, and grasp and damage against
epsilon with the Pareto frontier marked (PNG)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .figures import _plt
from .files import save_figure
from .realistic import Rate, _holdable_only, _law_key, cells, law_label, pareto_front

_MARKERS = {"budget": "o", "paper": "s", "fixed_low": "v", "fixed_high": "^"}


def _series(rows: Sequence[dict[str, Any]], holdable_only: bool):
    """{law: {k: [(eps, Rate)]}} with the baselines' single point at eps None."""
    out: dict[str, dict[float, list]] = {}
    for (law, k, e), rs in cells(rows).items():
        rate = Rate.of(_holdable_only(rs) if holdable_only else rs)
        if rate.n:
            out.setdefault(law, {}).setdefault(k, []).append((e, rate))
    for by_k in out.values():
        for pts in by_k.values():
            pts.sort(key=lambda p: p[0] or 0.0)
    return out


def grasp_damage_png(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """One panel per k: grasp % against damage % for each law (epsilon along the strain laws'
    curves); top row all trials, bottom row the objects holdable within the bound."""
    plt = _plt()
    ks = sorted({float(r["k_n_per_m"]) for r in rows})
    fig, axes = plt.subplots(2, len(ks), figsize=(3.2 * len(ks), 6.4), squeeze=False)
    for row_i, holdable_only in enumerate((False, True)):
        series = _series(rows, holdable_only)
        for col, k in enumerate(ks):
            ax = axes[row_i][col]
            for i, law in enumerate(sorted(series, key=_law_key)):
                pts = series[law].get(k, [])
                if not pts:
                    continue
                x = [p[1].damage_pct for p in pts]
                y = [p[1].grasp_pct for p in pts]
                style = "-" if pts[0][0] is not None else ""
                ax.plot(
                    x, y, style, marker=_MARKERS.get(law, "x"), color=f"C{i}", label=law_label(law)
                )
                for e, rate in pts:
                    if e is not None:
                        ax.annotate(
                            f"{e:g}", (rate.damage_pct, rate.grasp_pct), fontsize=6,
                            xytext=(2, 2), textcoords="offset points",
                        )  # fmt: skip
            ax.set_xlim(-5, 105)
            ax.set_ylim(-5, 105)
            ax.set_title(f"k = {k:g} N/m" + (", holdable" if holdable_only else ""), fontsize=9)
            ax.set_xlabel("damage (%)", fontsize=8)
            if col == 0:
                ax.set_ylabel("grasp (%)", fontsize=8)
            ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="lower right")
    fig.suptitle("realistic preset: grasp vs damage (labels: ε in %)", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)


def pareto_png(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Per k: grasp (solid) and damage (dashed) against epsilon for each strain law, holdable
    objects, the Pareto-optimal epsilons circled; the baselines as flat lines."""
    plt = _plt()
    series = _series(rows, holdable_only=True)
    ks = sorted({float(r["k_n_per_m"]) for r in rows})
    fig, axes = plt.subplots(1, len(ks), figsize=(3.2 * len(ks), 3.6), squeeze=False)
    for col, k in enumerate(ks):
        ax = axes[0][col]
        for i, law in enumerate(sorted(series, key=_law_key)):
            pts = series[law].get(k, [])
            if not pts:
                continue
            color = f"C{i}"
            if pts[0][0] is None:  # a baseline: no epsilon
                rate = pts[0][1]
                ax.axhline(rate.grasp_pct, color=color, lw=0.8, label=f"{law_label(law)} grasp")
                ax.axhline(rate.damage_pct, color=color, lw=0.8, ls=":")
                continue
            eps = [p[0] for p in pts]
            ax.plot(eps, [p[1].grasp_pct for p in pts], "-o", ms=3, color=color,
                    label=f"{law_label(law)} grasp")  # fmt: skip
            ax.plot(eps, [p[1].damage_pct for p in pts], "--", color=color, lw=1)
            front = set(pareto_front([(p[1].grasp_pct, p[1].damage_pct, p[0]) for p in pts]))
            for e, rate in pts:
                if e in front:
                    ax.plot(e, rate.grasp_pct, "o", mfc="none", mec=color, ms=9)
        ax.set_title(f"k = {k:g} N/m", fontsize=9)
        ax.set_xlabel("ε (%)", fontsize=8)
        ax.set_ylim(-5, 105)
        ax.grid(alpha=0.3)
        if col == 0:
            ax.set_ylabel("grasp (solid) / damage (dashed) %", fontsize=8)
    axes[0][0].legend(fontsize=6, loc="center left")
    fig.suptitle("ε trade-off, holdable objects (circles: the Pareto frontier)", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)
