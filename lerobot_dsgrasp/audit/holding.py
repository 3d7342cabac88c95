"""The holding load of recorded sessions: what each hold cost the gripper's servo, read from
the robots' telemetry sidecars (`dsgrasp-holding-load --sessions=<dir>`, docs/hardware.md
"Holding load on a real arm").

A session's hold is where the gripper was asked to close: the ticks whose `gripper.pos`
request is at or below `closed_below` (a leader squeezed shut, the scripted teleop's 0), from
`settle_s` after the first such request to the first request above it again. Over it: the
mean and peak of `dsgrasp.gripper_load` (|Present_Load|) and `dsgrasp.gripper_current_a`, and
`dsgrasp.gripper_temperature_c` at its start and end (the servo's whole degrees, read once a
second) with the rise per minute over the hold's last minute. The controller that owned the
gripper comes from the session's manifest (`off`: LeRobot's pass-through, the stock gripper).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.gripper.sidecar import Session, find_sessions, read_session

GRIPPER_POS = "gripper.pos"


def hold_window(session: Session, closed_below: float, settle_s: float) -> slice | None:
    """The ticks of the session's first hold (see the module docstring), or None."""
    if GRIPPER_POS not in session.action_names:
        return None
    request = session.action[:, session.action_names.index(GRIPPER_POS)].astype(float)
    closed = np.flatnonzero(request <= closed_below)
    if closed.size == 0:
        return None
    first = int(closed[0])
    reopened = np.flatnonzero(request[first:] > closed_below)
    end = first + int(reopened[0]) if reopened.size else len(request)
    t = session.t
    start = first + int(np.searchsorted(t[first:end], t[first] + settle_s))
    return slice(start, end) if end - start >= 2 else None


def _stats(values: np.ndarray) -> tuple[float, float]:
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return math.nan, math.nan
    return float(finite.mean()), float(finite.max())


def _temperature(t: np.ndarray, temp: np.ndarray) -> tuple[float, float, float]:
    """Start and end temperature, and the rise per minute over the last minute."""
    ok = np.isfinite(temp)
    if not ok.any():
        return math.nan, math.nan, math.nan
    t, temp = t[ok], temp[ok]
    last = t >= t[-1] - 60.0
    slope = math.nan
    if last.sum() >= 2 and t[last][-1] > t[last][0]:
        slope = 60.0 * float(np.polyfit(t[last], temp[last], 1)[0])
    return float(temp[0]), float(temp[-1]), slope


def session_summary(path: Path, closed_below: float = 5.0, settle_s: float = 2.0) -> dict:
    """One session's hold, as a row (NaN where the robot did not record a key)."""
    s = read_session(path)
    row = {
        "session": path.name,
        "robot": s.manifest.get("robot_type"),
        "controller": s.manifest.get("controller"),
        "hold_s": 0.0,
    }
    window = hold_window(s, closed_below, settle_s)
    nan = np.full(len(s), math.nan)
    tel = {k: s.telemetry.get(k, nan) for k in (*tm.HOLDING_KEYS, tm.BUS_FAULTS)}
    if window is None:
        return {**row, "note": f"no request at or below {closed_below:g} held past {settle_s:g} s"}
    t = s.t[window]
    row["hold_s"] = float(t[-1] - t[0])
    row["load_mean"], row["load_peak"] = _stats(tel[tm.GRIPPER_LOAD][window])
    row["current_mean_a"], row["current_peak_a"] = _stats(tel[tm.GRIPPER_CURRENT][window])
    temps = _temperature(t, tel[tm.GRIPPER_TEMPERATURE][window])
    row["temp_start_c"], row["temp_end_c"], row["temp_rise_c_per_min"] = temps
    faults = tel[tm.BUS_FAULTS][window]
    row["bus_faults"] = (
        float(np.nanmax(faults) - np.nanmin(faults)) if np.isfinite(faults).any() else math.nan
    )
    return row


def summarize(root: str | Path, closed_below: float = 5.0, settle_s: float = 2.0) -> list[dict]:
    paths = find_sessions(root)
    if not paths:
        raise FileNotFoundError(
            f"sessions={str(root)!r} holds no telemetry session (a folder with a manifest.json); "
            "expected a robot's --robot.telemetry_dir or one session folder in it"
        )
    return [session_summary(p, closed_below, settle_s) for p in paths]


def _f(x, fmt: str) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def markdown(rows: list[dict]) -> str:
    lines = [
        "# Holding load of recorded sessions",
        "",
        "| session | controller | hold (s) | load mean / peak | current mean / peak (A) | "
        "temperature start / end (C) | rise, last minute (C/min) | bus faults |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "note" in r:
            lines.append(f"| {r['session']} | {r['controller']} | - | {r['note']} | | | | |")
            continue
        lines.append(
            f"| {r['session']} | {r['controller']} | {r['hold_s']:.0f} | "
            f"{_f(r['load_mean'], '.0f')} / {_f(r['load_peak'], '.0f')} | "
            f"{_f(r['current_mean_a'], '.3f')} / {_f(r['current_peak_a'], '.3f')} | "
            f"{_f(r['temp_start_c'], '.0f')} / {_f(r['temp_end_c'], '.0f')} | "
            f"{_f(r['temp_rise_c_per_min'], '.2f')} | {_f(r['bus_faults'], '.0f')} |"
        )
    return "\n".join(lines) + "\n"
