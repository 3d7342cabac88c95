"""The audit's outputs: a terminal table, a JSON report and one PNG per episode."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from lerobot_dsgrasp.gripper import telemetry as tm

from .dataset import DatasetInfo, EpisodeTrace
from .episode import GraspAudit
from .whatif import OPEN_LOOP_NOTE, WhatIf, WhatIfTrace


def _f(v, fmt: str = ".2f") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return format(v, fmt)


def _i(v) -> str:
    return "-" if v is None else str(v)


def audit_table(audits: list[GraspAudit]) -> str:
    truth = any(a.true_peak_pct is not None for a in audits)
    head = [
        "ep",
        "grasp",
        "eps%",
        "contact",
        "commit",
        "timeout",
        "peak r^%",
        "settled r^%",
        "F^ N",
        "grip eff",
        "bound",
    ]
    if truth:
        head += ["true pk%", "true set%", "true>eps", "damage"]
    rows = []
    for a in audits:
        row = [
            str(a.episode),
            _i(a.grasp if a.grasp >= 0 else None),
            _f(a.epsilon_pct),
            _i(a.contact_tick),
            _i(a.commit_tick),
            _f(a.timeout),
            _f(a.peak_r_hat_pct),
            _f(a.settled_r_hat_pct),
            _f(a.grip_force_n),
            _f(a.grip_effort, ".3g"),
            "held" if a.bound_held else f"BROKEN({a.closed_past_epsilon_ticks})",
        ]
        if truth:
            row += [
                _f(a.true_peak_pct),
                _f(a.true_settled_pct),
                _f(a.true_above_epsilon),
                _f(a.damage),
            ]
        rows.append(row)
    legend = (
        "ticks from the grasp start; settled = median of the last 10 of 20 hold ticks; "
        "bound held = no closing command with r_hat >= epsilon"
    )
    if truth:
        legend += "; true>eps and damage need >= 5 consecutive ticks above the line"
    return _format(head, rows) + "\n" + legend


def whatif_table(results: list[WhatIf]) -> str:
    head = [
        "ep",
        "grasp",
        "eps%",
        "contact",
        "commit",
        "gap mm",
        "r^ stop%",
        "rec commit",
        "rec gap mm",
        "r^ at rec%",
        "outcome",
    ]
    rows = [
        [
            str(w.episode),
            _i(w.grasp if w.grasp >= 0 else None),
            _f(w.epsilon_pct),
            _i(w.contact_tick),
            _i(w.commit_tick),
            _f(w.stop_gap_mm),
            _f(w.r_hat_at_stop_pct),
            _i(w.recorded_commit_tick),
            _f(w.recorded_stop_gap_mm),
            _f(w.r_hat_at_recorded_stop_pct),
            w.outcome,
        ]
        for w in results
    ]
    return _format(head, rows) + "\n" + OPEN_LOOP_NOTE


def _format(head: list[str], rows: list[list[str]]) -> str:
    widths = [
        max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(head)
    ]
    lines = ["  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True))]
    lines.append("  ".join("-" * w for w in widths))
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(lines)


def summary(audits: list[GraspAudit]) -> dict:
    grasps = [a for a in audits if a.grasp >= 0]
    out = {
        "episodes": len({a.episode for a in audits}),
        "grasps": len(grasps),
        "bound_broken": sum(not a.bound_held for a in grasps),
        "timeouts": sum(a.timeout for a in grasps),
        "violations": sum(a.violation for a in grasps),
    }
    if any(a.damage is not None for a in grasps):
        out["damaged"] = sum(bool(a.damage) for a in grasps)
        out["true_above_epsilon"] = sum(bool(a.true_above_epsilon) for a in grasps)
    return out


def write_json(
    path: Path,
    info: DatasetInfo,
    audits: list[GraspAudit],
    settings: dict,
    whatifs: list[WhatIf] | None = None,
    whatif_config: dict | None = None,
) -> None:
    report = {
        "dataset": {
            "root": str(info.root),
            "repo_id": info.repo_id,
            "robot_type": info.robot_type,
            "fps": info.fps,
            "total_episodes": info.total_episodes,
        },
        "settings": settings,
        "summary": summary(audits),
        "grasps": [a.as_dict() for a in audits],
    }
    if whatifs is not None:
        report["what_if"] = {
            "note": OPEN_LOOP_NOTE,
            "config": whatif_config,
            "grasps": [w.as_dict() for w in whatifs],
        }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=2, default=_json_default) + "\n")


def _json_default(v):
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, Path):
        return str(v)
    raise TypeError(f"not JSON serialisable: {type(v).__name__}")


def plot_episode(
    path: Path,
    trace: EpisodeTrace,
    audits: list[GraspAudit],
    whatif_traces: dict[int, WhatIfTrace] | None = None,
    whatif_eps_pct: float | None = None,
) -> None:
    """Effort, r_hat against epsilon (and true strain, what-if r_hat), jaw gap; latches marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    st = trace.state
    t = np.arange(len(trace))
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    ax_e, ax_r, ax_g = axes
    ax_e.plot(t, st[tm.EFFORT], lw=1, label="effort")
    ax_e.set_ylabel("effort (sensor units)")
    ax_r.plot(t, st[tm.STRAIN_HAT] * 100, lw=1.2, label="r_hat")
    ax_r.plot(t, st[tm.EPSILON] * 100, "k--", lw=1, label="epsilon")
    if tm.TRUE_STRAIN in st:
        ax_r.plot(t, st[tm.TRUE_STRAIN] * 100, lw=1, color="tab:red", label="true strain")
    for a in audits:
        if a.grasp < 0:
            continue
        if whatif_traces and a.grasp in whatif_traces:
            wt = whatif_traces[a.grasp]
            ts = a.start_frame + np.arange(len(wt.r_hat))
            ax_r.plot(
                ts,
                wt.r_hat * 100,
                ":",
                color="tab:purple",
                lw=1.5,
                label=f"what-if r_hat (eps {whatif_eps_pct:g} %)" if a.grasp == 0 else None,
            )
        if not np.isnan(a.baseline_effort):
            ax_e.axhline(a.baseline_effort, color="gray", lw=0.8, ls=":")
        for ax in axes:
            if a.contact_tick is not None:
                ax.axvline(
                    a.start_frame + a.contact_tick,
                    color="tab:green",
                    lw=1,
                    label="contact latch" if ax is ax_e and a.grasp == 0 else None,
                )
            if a.commit_tick is not None:
                ax.axvline(
                    a.start_frame + a.commit_tick,
                    color="tab:orange",
                    lw=1,
                    ls="--",
                    label="commit" if ax is ax_e and a.grasp == 0 else None,
                )
    if whatif_traces and whatif_eps_pct is not None:
        ax_r.axhline(whatif_eps_pct, color="tab:purple", ls="--", lw=0.8, label="what-if epsilon")
    ax_r.set_ylabel("strain (%)")
    ax_g.plot(t, st[tm.GAP_MM], lw=1.2, label="jaw gap")
    ax_g.set_ylabel("jaw gap (mm)")
    ax_g.set_xlabel(f"frame ({trace.fps:g} Hz)")
    for ax in axes:
        ax.legend(loc="best", fontsize=7)
        ax.grid(alpha=0.3)
    broken = [a for a in audits if a.violation]
    fig.suptitle(f"episode {trace.episode_index}" + (" - BOUND BROKEN" if broken else ""))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
