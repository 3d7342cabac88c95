"""The realistic preset's report (issue 10): grasp and damage per law, k and epsilon, over all
trials and over the objects holdable within the bound; why grasps failed; the push phase; the
stillness check; the Pareto frontier of epsilon; the targets, printed.

A "law" is a controller as a user would pick it: the strain controller under its hold law
(`hold_law`, the certified default or the paper's; rows without the field ran the paper's
law), or one of the fixed-force baselines. "Holdable within the bound" = bound_margin >= 1.2:
the object's friction margin 2 mu F / (m (g + a)) at the bound's force eps_ref k_min D
(eps_ref = 1.4 %), fixed by the object and the lift, not by the epsilon a trial ran.
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lerobot_dsgrasp.control.faults import FaultCode

HOLDABLE_MARGIN = 1.2
TARGET_GRASP_PCT = 90.0
TARGET_EPS_PCT = 1.4
STILL_MARGIN = 3.0
STILL_MM_S = 1.0
LAW_ORDER = ("budget", "paper", "fixed_low", "fixed_high")
LAW_LABELS = {
    "budget": "Certified (budget law)",
    "paper": "Paper's law",
    "fixed_low": "Gentle (stop on contact)",
    "fixed_high": "Aggressive (fixed_high)",
}


def law_of(row: dict[str, Any]) -> str:
    if row["method"] != "strain":
        return str(row["method"])
    return str(row.get("hold_law") or "paper")


def law_label(law: str) -> str:
    return LAW_LABELS.get(law, law)


def _law_key(law: str) -> int:
    return LAW_ORDER.index(law) if law in LAW_ORDER else len(LAW_ORDER)


def holdable(row: dict[str, Any]) -> bool:
    m = row.get("bound_margin")
    return m is not None and math.isfinite(float(m)) and float(m) >= HOLDABLE_MARGIN


@dataclass(frozen=True)
class Rate:
    n: int
    grasp_pct: float
    damage_pct: float

    @classmethod
    def of(cls, rows: Sequence[dict[str, Any]]) -> Rate:
        if not rows:
            return cls(0, float("nan"), float("nan"))
        return cls(
            len(rows),
            100.0 * float(np.mean([bool(r["success"]) for r in rows])),
            100.0 * float(np.mean([bool(r["damage"]) for r in rows])),
        )

    def text(self) -> str:
        if self.n == 0:
            return "–"
        return f"{self.grasp_pct:.0f} / {self.damage_pct:.0f}"


def cells(rows: Sequence[dict[str, Any]]) -> dict[tuple[str, float, float | None], list[dict]]:
    """Rows grouped by (law, k, epsilon); the baselines' epsilon is None."""
    groups: dict[tuple[str, float, float | None], list[dict]] = defaultdict(list)
    for r in rows:
        law = law_of(r)
        eps = float(r["epsilon_pct"]) if r["method"] == "strain" else None
        groups[(law, float(r["k_n_per_m"]), eps)].append(r)
    return groups


def pareto_front(points: Sequence[tuple[float, float, float]]) -> list[float]:
    """Epsilons (third item) of (grasp %, damage %, eps) points no other point beats: none with
    grasp >= and damage <= and one of them strictly."""
    front = []
    for g, d, e in points:
        dominated = any(
            (g2 >= g and d2 <= d) and (g2 > g or d2 < d) for g2, d2, _ in points if _ != e
        )
        if not dominated:
            front.append(e)
    return sorted(front)


def _fmt_eps(e: float | None) -> str:
    return "–" if e is None else f"{e:g} %"


def grid_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Grasp / damage (%) per law and epsilon (rows) and k (columns): all trials, then the
    holdable ones."""
    groups = cells(rows)
    ks = sorted({k for _, k, _ in groups})
    keys = sorted({(law, e) for law, _, e in groups}, key=lambda x: (_law_key(x[0]), x[1] or 0))
    out = []
    for title, pick in (
        ("all trials", lambda rs: rs),
        (f"holdable within the bound (bound_margin >= {HOLDABLE_MARGIN:g})", _holdable_only),
    ):
        out += [
            f"Grasp / damage (%), {title}; n per cell in the last column.",
            "",
            "| Law | ε | " + " | ".join(f"k = {k:g}" for k in ks) + " | n |",
            "|---|---|" + "---|" * len(ks) + "---|",
        ]
        for law, e in keys:
            rates = [Rate.of(pick(groups.get((law, k, e), []))) for k in ks]
            ns = sorted({r.n for r in rates if r.n})
            out.append(
                f"| {law_label(law)} | {_fmt_eps(e)} | "
                + " | ".join(r.text() for r in rates)
                + f" | {'/'.join(map(str, ns))} |"
            )
        out.append("")
    return "\n".join(out)


def _holdable_only(rows: Sequence[dict[str, Any]]) -> list[dict]:
    return [r for r in rows if holdable(r)]


def outcome_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Why trials failed, per law (all k and epsilon pooled), and at k_min."""
    k_min = min(float(r["k_n_per_m"]) for r in rows)
    names = sorted({r["outcome"] for r in rows if r.get("outcome")})
    out = [
        "Outcomes per law (counts; `held` = success), all k pooled, then k = k_min:",
        "",
        "| Law | k | " + " | ".join(names) + " |",
        "|---|---|" + "---|" * len(names),
    ]
    by_law: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by_law[law_of(r)].append(r)
    for law in sorted(by_law, key=_law_key):
        for scope, rs in (
            ("all", by_law[law]),
            (f"{k_min:g}", [r for r in by_law[law] if float(r["k_n_per_m"]) == k_min]),
        ):
            c = Counter(r["outcome"] for r in rs)
            out.append(
                f"| {law_label(law)} | {scope} | " + " | ".join(str(c[n]) for n in names) + " |"
            )
    return "\n".join(out) + "\n"


def push_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The push phase: how often the latch fired before the object reached the fixed pad, and
    what became of those trials."""
    out = [
        "Push phase: the contact latch fired while the moving pad was still pushing the object "
        "across the table (before the fixed pad carried force); push-through: the budget law "
        "took a latch wider than the object as a push and closed on (docs/method.md section 4).",
        "",
        "| Law | trials | pushed > 0.5 mm | latched during the push | of those: held | "
        "outcomes of those | push-through | of those: held | outcomes of those |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    by_law: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by_law[law_of(r)].append(r)
    for law in sorted(by_law, key=_law_key):
        rs = by_law[law]
        pushed = [r for r in rs if float(r.get("push_mm") or 0.0) > 0.5]
        latched = [r for r in rs if r.get("latched_during_push")]
        held = sum(bool(r["success"]) for r in latched)
        through = [r for r in rs if int(r.get("push_tick", -1)) >= 0]
        out.append(
            f"| {law_label(law)} | {len(rs)} | {len(pushed)} | {len(latched)} | {held} | "
            f"{_outcomes(latched)} | {len(through)} | {sum(bool(r['success']) for r in through)} "
            f"| {_outcomes(through)} |"
        )
    return "\n".join(out) + "\n"


def closing_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """How long the closes took to commit at k_min, per law and epsilon: a push near its bound
    crawls (docs/method.md section 4), and the trial's timeout is the protocol's patience."""
    k_min = min(float(r["k_n_per_m"]) for r in rows)
    out = [
        f"Closing time (s) to the commit, k = {k_min:g} N/m, closes that held: median, 90th "
        "percentile and largest; the closes that timed out (the trial's timeout_ticks); and why "
        "the holdable objects that were not held failed.",
        "",
        "| Law | ε | held | median | 90 % | max | timed out | holdable, not held |",
        "|---|---|---|---|---|---|---|---|",
    ]
    by_cell: dict[tuple[str, float], list[dict]] = defaultdict(list)
    for r in rows:
        if float(r["k_n_per_m"]) == k_min:  # a fixed-force baseline ignores epsilon
            eps = float(r["epsilon_pct"]) if r["method"] == "strain" else -1.0
            by_cell[(law_of(r), eps)].append(r)
    for (law, eps), rs in sorted(by_cell.items(), key=lambda c: (_law_key(c[0][0]), c[0][1])):
        t = np.array([float(r["closing_time_s"]) for r in rs if r["success"]])
        stats = (
            " | ".join(f"{v:.1f}" for v in (np.median(t), np.percentile(t, 90), t.max()))
            if t.size
            else "– | – | –"
        )
        e = _fmt_eps(eps if eps >= 0.0 else None)
        timed = sum(bool(r.get("timeout")) for r in rs)
        failed = [r for r in rs if holdable(r) and not r["success"]]
        out.append(
            f"| {law_label(law)} | {e} | {t.size} | {stats} | {timed} | {_outcomes(failed)} |"
        )
    return "\n".join(out) + "\n"


def _outcomes(rows: Sequence[dict[str, Any]]) -> str:
    """Outcome counts, an abort named by its fault code."""

    def named(r: dict[str, Any]) -> str:
        code = int(r.get("fault_code") or 0)
        if r["outcome"] == "aborted" and code in FaultCode._value2member_map_:
            return f"aborted ({FaultCode(code).name})"
        return r["outcome"]

    c = Counter(named(r) for r in rows)
    return ", ".join(f"{n} {k}" for k, n in c.most_common()) or "–"


def stillness(rows: Sequence[dict[str, Any]]) -> tuple[int, int, float]:
    """Held trials with grip_margin >= 3: (count, how many under 1 mm/s, max speed mm/s)."""
    speeds = [
        float(r["cube_speed_top_mm_s"])
        for r in rows
        if r.get("outcome") == "held" and float(r.get("grip_margin") or 0.0) >= STILL_MARGIN
    ]
    if not speeds:
        return 0, 0, float("nan")
    return len(speeds), sum(s < STILL_MM_S for s in speeds), max(speeds)


def pareto_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Per strain law and k: the epsilons on the (grasp up, damage down) Pareto frontier."""
    groups = cells(rows)
    laws = sorted({law for law, _, e in groups if e is not None}, key=_law_key)
    ks = sorted({k for _, k, _ in groups})
    out = [
        "Pareto frontier of ε (grasp up, damage down), holdable objects; grasp / damage (%):",
        "",
        "| Law | k | frontier |",
        "|---|---|---|",
    ]
    for law in laws:
        for k in ks:
            pts = {}
            for (lw, kk, e), rs in groups.items():
                if lw == law and kk == k and e is not None:
                    rate = Rate.of(_holdable_only(rs))
                    if rate.n:
                        pts[e] = rate
            front = pareto_front([(r.grasp_pct, r.damage_pct, e) for e, r in pts.items()])
            text = ", ".join(f"{e:g} % ({pts[e].text()})" for e in front)
            out.append(f"| {law_label(law)} | {k:g} | {text or '–'} |")
    return "\n".join(out) + "\n"


SUBSETS: tuple[tuple[str, Any], ...] = (
    ("push <= 0.5 mm", lambda r: float(r.get("push_mm") or 0.0) <= 0.5),
    ("push 0.5-2 mm", lambda r: 0.5 < float(r.get("push_mm") or 0.0) <= 2.0),
    ("push > 2 mm", lambda r: float(r.get("push_mm") or 0.0) > 2.0),
    ("pad μ < 0.85", lambda r: float(r.get("pad_friction") or 0.0) < 0.85),
    ("pad μ >= 0.85", lambda r: float(r.get("pad_friction") or 0.0) >= 0.85),
    ("mass < 50 g", lambda r: float(r.get("object_mass_kg") or 0.0) < 0.05),
    ("mass >= 50 g", lambda r: float(r.get("object_mass_kg") or 0.0) >= 0.05),
    ("cube", lambda r: r.get("object_family") == "cube"),
    ("bar", lambda r: r.get("object_family") == "bar"),
)


def where_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """At k_min, holdable objects: grasp / damage per law and epsilon, split by what was
    drawn (push distance, pad friction, mass, family): where the target is reached."""
    k_min = min(float(r["k_n_per_m"]) for r in rows)
    groups = cells(rows)
    keys = sorted(
        {(law, e) for law, k, e in groups if k == k_min},
        key=lambda x: (_law_key(x[0]), x[1] or 0.0),
    )
    names = [n for n, _ in SUBSETS]
    out = [
        f"Where it holds: k = {k_min:g} N/m, holdable objects, grasp / damage (%) (n) by what "
        "the seed drew:",
        "",
        "| Law | ε | " + " | ".join(names) + " |",
        "|---|---|" + "---|" * len(names),
    ]
    for law, e in keys:
        rs = _holdable_only(groups[(law, k_min, e)])
        texts = []
        for _, pick in SUBSETS:
            rate = Rate.of([r for r in rs if pick(r)])
            texts.append(f"{rate.text()} ({rate.n})" if rate.n else "–")
        out.append(f"| {law_label(law)} | {_fmt_eps(e)} | " + " | ".join(texts) + " |")
    return "\n".join(out) + "\n"


def target_lines(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The issue's targets, measured: the k_min grasp target per law, the stillness check, and
    the objects no law can hold within the bound."""
    k_min = min(float(r["k_n_per_m"]) for r in rows)
    groups = cells(rows)
    lines = [f"targets (k_min = {k_min:g} N/m, holdable = bound_margin >= {HOLDABLE_MARGIN:g}):"]
    laws = sorted({law for law, _, _ in groups}, key=_law_key)
    for law in laws:
        best: tuple[float, float, float | None, int] | None = None
        reached = []
        for (lw, k, e), rs in sorted(groups.items(), key=lambda kv: kv[0][2] or 0.0):
            if lw != law or k != k_min:
                continue
            rate = Rate.of(_holdable_only(rs))
            if not rate.n:
                continue
            within = e is None or e <= TARGET_EPS_PCT
            if within and rate.damage_pct == 0.0 and (best is None or rate.grasp_pct > best[0]):
                best = (rate.grasp_pct, rate.damage_pct, e, rate.n)
            if within and rate.damage_pct == 0.0 and rate.grasp_pct >= TARGET_GRASP_PCT:
                reached.append(_fmt_eps(e))
        verdict = f"reached at {', '.join(reached)}" if reached else "NOT reached"
        if best is None:
            detail = "no damage-free cell at eps <= 1.4 %"
        else:
            g, _, e, n = best
            detail = f"best damage-free: {g:.0f} % grasp at eps {_fmt_eps(e)} (n={n})"
        lines.append(
            f"  grasp >= {TARGET_GRASP_PCT:.0f} %, damage 0 %, eps <= {TARGET_EPS_PCT:g} % "
            f"[{law_label(law)}]: {verdict}; {detail}"
        )
    n, still, vmax = stillness(rows)
    lines.append(
        f"  still at the top (held, grip_margin >= {STILL_MARGIN:g}): {still}/{n} under "
        f"{STILL_MM_S:g} mm/s, max {vmax:.2f} mm/s"
    )
    unholdable = [r for r in rows if float(r.get("bound_margin") or 0.0) < 1.0]
    frac = 100.0 * len(unholdable) / len(rows)
    lines.append(
        f"  physics: {len(unholdable)} of {len(rows)} trials ({frac:.0f} %) drew an object the "
        "bound's force cannot hold even rigidly (bound_margin < 1: too heavy or slippery)"
    )
    return lines


def realistic_markdown(rows: Sequence[dict[str, Any]]) -> str:
    parts = [
        "# Realistic preset: grasp and damage per law",
        "",
        "```",
        *target_lines(rows),
        "```",
        "",
        grid_markdown(rows),
        pareto_markdown(rows),
        where_markdown(rows),
        outcome_markdown(rows),
        push_markdown(rows),
        closing_markdown(rows),
    ]
    return "\n".join(parts)
