"""The audit's outputs: a terminal table, a JSON report and one PNG per episode."""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import numpy as np

from lerobot_dsgrasp.gripper import telemetry as tm

from .checks import BROKEN, EXTERNAL_LOAD, HELD, NO_GRASP, VERDICT_LEGEND
from .dataset import DatasetInfo, EpisodeTrace
from .grasp import GraspAudit
from .whatif import OPEN_LOOP_NOTE, WhatIf, WhatIfTrace


def _f(v, fmt: str = ".2f") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return format(v, fmt)


def _i(v) -> str:
    return "-" if v is None else str(v)


def verdict_cell(a: GraspAudit) -> str:
    """How a verdict reads in the table and the PNG titles (audit/checks.py)."""
    return BROKEN.upper() if a.verdict == BROKEN else a.verdict


def episode_title(episode: int, audits: list[GraspAudit]) -> str:
    """The PNG title: each grasp's verdict, as the table shows it."""
    grasps = [a for a in audits if a.grasp >= 0]
    if not grasps:
        return f"episode {episode}: {NO_GRASP}"
    return f"episode {episode}: " + ", ".join(f"grasp {a.grasp} {verdict_cell(a)}" for a in grasps)


TICKS_NOTE = (
    "contact, commit: controller ticks from the grasp's start frame (its frame = start + tick; "
    "the PNGs mark them on the episode's frames)"
)


def audit_table(audits: list[GraspAudit], damage_ticks: int = 5) -> str:
    truth = any(a.true_peak_pct is not None for a in audits)
    head = ["ep", "grasp", "start", "eps%", "contact", "commit", "timeout", "peak r^%"]
    head += ["settled r^%", "F^ N", "grip eff", "relief", "arm hold", "faults"]
    if truth:
        head += ["true pk%", "true set%", "true>eps", "damage"]
    head.append("verdict")
    rows = []
    for a in audits:
        grasp = a.grasp >= 0
        row = [
            str(a.episode),
            _i(a.grasp if grasp else None),
            _i(a.start_frame if grasp else None),
            _f(a.epsilon_pct),
            _i(a.contact_tick),
            _i(a.commit_tick),
            _f(a.timeout) if grasp else "-",
            _f(a.peak_r_hat_pct),
            _f(a.settled_r_hat_pct),
            _f(a.grip_force_n),
            _f(a.grip_effort, ".3g"),
            _i(a.relief_events if grasp else None),
            _i(a.arm_hold_events if grasp else None),
            ",".join(a.faults) or "-",
        ]
        if truth:
            row += [
                _f(a.true_peak_pct),
                _f(a.true_settled_pct),
                _f(a.true_above_epsilon),
                _f(a.damage),
            ]
        row.append(verdict_cell(a))
        rows.append(row)
    legend = (
        f"{TICKS_NOTE}; settled = median of the last 10 of 20 hold ticks; relief = hold "
        "relief acts (the jaw gave way to a load from outside it); "
        + VERDICT_LEGEND.format(ticks=damage_ticks)
    )
    if truth:
        legend += f"; true>eps and damage need >= {damage_ticks} consecutive ticks above the line"
    return _format(head, rows) + "\n" + "\n".join(textwrap.wrap(legend, 100))


def findings(audits: list[GraspAudit]) -> list[str]:
    """What the table cannot show: why each broken grasp broke, then the notes; a note that
    several grasps share is printed once, with how many and which episodes."""
    lines, shared = [], {}
    for a in audits:
        for n in a.notes:
            if n not in a.reasons:
                shared.setdefault(n, []).append(a)
    for a in audits:
        if a.verdict in (BROKEN, EXTERNAL_LOAD):
            where = f"episode {a.episode} grasp {a.grasp}"
            lines.append(f"{where} {verdict_cell(a)}: " + "; ".join(a.reasons))
    for note, owners in shared.items():
        if len(owners) == 1:
            a = owners[0]
            where = f"episode {a.episode}" + (f" grasp {a.grasp}" if a.grasp >= 0 else "")
            lines.append(f"{where}: {note}")
        else:
            eps = sorted({a.episode for a in owners})
            shown = ", ".join(map(str, eps[:8])) + (" ..." if len(eps) > 8 else "")
            lines.append(f"{len(owners)} grasps (episodes {shown}): {note}")
    return lines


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
    """Counts of the verdicts (violations = broken grasps), timeouts, aborts and faults."""
    grasps = [a for a in audits if a.grasp >= 0]
    faults: dict[str, int] = {}
    for a in grasps:
        for name in a.faults:
            faults[name] = faults.get(name, 0) + 1
    broken = sum(a.verdict == BROKEN for a in grasps)
    out = {
        "episodes": len({a.episode for a in audits}),
        "grasps": len(grasps),
        "held": sum(a.verdict == HELD for a in grasps),
        "broken": broken,
        "external_load": sum(a.verdict == EXTERNAL_LOAD for a in grasps),
        "relief_events": sum(a.relief_events for a in grasps),
        "arm_hold_events": sum(a.arm_hold_events for a in grasps),
        "bound_broken": broken,
        "violations": sum(a.violation for a in audits),
        "no_grasp_episodes": sum(a.verdict == NO_GRASP for a in audits),
        "timeouts": sum(a.timeout for a in grasps),
        "aborted": sum(a.aborted for a in grasps),
        "faults": faults,
    }
    if any(a.damage is not None for a in grasps):
        out["damaged"] = sum(bool(a.damage) for a in grasps)
        out["true_above_epsilon"] = sum(bool(a.true_above_epsilon) for a in grasps)
    return out


def summary_line(s: dict) -> str:
    """The summary in words, as the CLI and the demo print it."""
    text = f"{s['grasps']} grasp(s) in {s['episodes']} episode(s): {s['held']} held, "
    text += f"{s['broken']} broken"
    if s.get("external_load"):
        text += f", {s['external_load']} external load"
    if s["no_grasp_episodes"]:
        text += f", {s['no_grasp_episodes']} episode(s) with no grasp"
    text += f"; {s['timeouts']} timeout(s), {s['aborted']} aborted"
    if s["faults"]:
        text += " (faults: " + ", ".join(f"{k} x{v}" for k, v in s["faults"].items()) + ")"
    if "damaged" in s:
        text += f"; {s['damaged']} damaged, true strain above epsilon in {s['true_above_epsilon']}"
    return text


def write_json(
    path: Path,
    info: DatasetInfo,
    audits: list[GraspAudit],
    settings: dict,
    whatifs: list[WhatIf] | None = None,
    whatif_config: dict | None = None,
    plots: dict[str, str] | None = None,
) -> None:
    """audit.json: the dataset, the settings, the summary, every grasp (verdict, checks,
    metrics), each episode's title and, for the PNGs drawn, the title each one carries."""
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
        "episodes": [
            {"episode": ep, "title": episode_title(ep, [a for a in audits if a.episode == ep])}
            for ep in sorted({a.episode for a in audits})
        ],
        "plots": plots or {},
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
) -> str:
    """Effort, r_hat against epsilon (and true strain, what-if r_hat), jaw gap; latches marked
    with their controller tick. Returns the title (each grasp's verdict, as in the table)."""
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
                    label="contact latch (tick)" if ax is ax_e and a.grasp == 0 else None,
                )
            if a.commit_tick is not None:
                ax.axvline(
                    a.start_frame + a.commit_tick,
                    color="tab:orange",
                    lw=1,
                    ls="--",
                    label="commit (tick)" if ax is ax_e and a.grasp == 0 else None,
                )
        if a.law == "budget" and a.contact_tick is not None and tm.BUDGET_MM in st:
            c = a.start_frame + a.contact_tick
            end = a.start_frame + a.n_ticks
            anchor = float(np.nanmax(st[tm.GAP_MM][max(0, c - 1) : c + 1]))
            ax_g.plot(
                np.arange(c, end),
                anchor - st[tm.BUDGET_MM][c:end],
                color="tab:purple",
                ls="--",
                lw=0.9,
                label="strain budget's limit" if a.grasp == 0 else None,
            )
        for tick, what in ((a.contact_tick, "contact"), (a.commit_tick, "commit")):
            if tick is not None:
                ax_g.annotate(
                    f"{what} tick {tick}",
                    (a.start_frame + tick, 1.0),
                    xycoords=("data", "axes fraction"),
                    fontsize=6,
                    rotation=90,
                    va="top",
                    ha="right",
                )
    if whatif_traces and whatif_eps_pct is not None:
        ax_r.axhline(whatif_eps_pct, color="tab:purple", ls="--", lw=0.8, label="what-if epsilon")
    ax_r.set_ylabel("strain (%)")
    ax_g.plot(t, st[tm.GAP_MM], lw=1.2, label="jaw gap")
    ax_g.set_ylabel("jaw gap (mm)")
    ax_g.set_xlabel(f"episode frame ({trace.fps:g} Hz); a grasp's ticks count from its start frame")
    for ax in axes:
        ax.legend(loc="best", fontsize=7)
        ax.grid(alpha=0.3)
    title = episode_title(trace.episode_index, audits)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return title


def plot_replay(path, result, cfg, sim_fps: float) -> str:
    """The true strain of both runs over the simulation's ticks (sim_fps a second: replay.py's
    SIM_FPS), split in two panels: the whole range (the unbounded squeeze reaches tens of %)
    and a zoom on the damage line, so the bounded run, epsilon and the line do not sit on top
    of each other. Returns the title.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(result.n_ticks)
    off, on = result.off.true_strain * 100, result.on.true_strain * 100
    eps, line = cfg.control.epsilon_pct, cfg.damage_strain_pct
    fig, (ax_all, ax_zoom) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    labels = {
        "off": "controller off (requests unbounded)",
        "on": f"controller on ({cfg.controller}, epsilon {eps:g} %)",
    }
    for ax in (ax_all, ax_zoom):
        ax.plot(t, off, color="tab:blue", label=labels["off"])
        ax.plot(t, on, color="tab:green", label=labels["on"])
        ax.axhline(line, color="tab:red", ls="--", lw=1, label=f"damage line {line:g} %")
        ax.axhline(eps, color="k", ls=":", lw=1, label=f"epsilon {eps:g} %")
        ax.grid(alpha=0.3)
    top = max(2.0 * line, 1.2 * float(np.nanmax(on, initial=0.0)), 1.2 * eps)
    ax_zoom.set_ylim(0.0, top)
    ax_all.set_ylabel("true strain (%)")
    ax_zoom.set_ylabel(f"true strain (%), 0-{top:.2g}")
    ax_zoom.set_xlabel(f"simulation tick ({sim_fps:g} Hz; {result.n_frames} recorded frames)")
    ax_all.legend(fontsize=7, loc="upper right")
    verdict = "BROKEN" if result.on.bound_broken else "held"
    title = (
        f"episode {result.episode}: k={cfg.k_n_per_m:g} N/m, D={cfg.diameter_mm:g} mm; "
        f"controller on: bound {verdict}, damage {'yes' if result.on.damage else 'no'}"
    )
    ax_all.set_title(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return title
