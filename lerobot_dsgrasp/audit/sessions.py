"""Audit robot sessions straight from their telemetry sidecar, without a dataset.

`lerobot-eval` (the `dsgrasp_sim` env with `--env.telemetry_sidecar=true`), `lerobot-teleoperate`
or a script drive a dsgrasp robot without recording a LeRobot dataset; their sidecar sessions
still hold every tick the robot ran. `dsgrasp-audit --session=<folder>` reads each session as
one trace (its ticks with an observation, in order: the telemetry is taken at the observation)
and audits it through the same `audit_dataset` as a recorded or rolled-out dataset; the
grasps are found by `dsgrasp.active` as in a dataset episode.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_dsgrasp.gripper.sidecar import (
    HAS_OBS,
    SidecarError,
    find_sessions,
    read_session,
    resolve_root,
)

from .dataset import DatasetError, DatasetInfo, EpisodeTrace


def control_period_s(manifest: dict) -> float:
    """The robot's control period from its manifest (the controller's; 20 ms by default)."""
    control = (manifest.get("config") or {}).get("control") or {}
    period = control.get("control_period_s") if isinstance(control, dict) else None
    return float(period) if isinstance(period, (int, float)) and period > 0 else 0.02


def loop_rates(traces: list[EpisodeTrace]) -> str:
    """The sessions' wall-clock loop rates, as the audit's header reports them."""
    rates = [t.manifest.get("loop_hz", float("nan")) for t in traces]
    rates = [r for r in rates if np.isfinite(r)]
    return f"loop {min(rates):.1f}-{max(rates):.1f} Hz (wall clock)" if rates else ""


def load_sessions(path: str | Path) -> tuple[DatasetInfo, list[EpisodeTrace], list[Path]]:
    """Each session under path (one session folder, or a root of them) as one trace; the
    trace's episode index is the session's position in start-time order."""
    root = resolve_root(path)
    found = find_sessions(root)
    if not found:
        raise DatasetError(
            f"no telemetry session under {str(root)!r} (a session folder holds manifest.json "
            "and ticks_000.bin; a robot writes one per connect under its telemetry_dir)"
        )
    traces, rates, types = [], [], set()
    for i, p in enumerate(found):
        try:
            s = read_session(p)
        except (SidecarError, OSError, ValueError) as e:
            raise DatasetError(f"telemetry sidecar {p}: {e}") from None
        rows = (s.flags & HAS_OBS) != 0
        state = {n: s.state[rows, j].astype(np.float64) for j, n in enumerate(s.state_names)}
        state.update({k: v[rows] for k, v in s.telemetry.items() if k not in state})
        action = {n: s.action[rows, j].astype(np.float64) for j, n in enumerate(s.action_names)}
        dt = np.diff(s.t[rows])
        span = float(np.sum(dt)) if dt.size else 0.0
        # the wall rate the session's loop ran at (a script or lerobot-eval may step the
        # simulation faster than real time); the frames themselves are control ticks
        rate = dt.size / span if span > 0 else float("nan")
        rates.append(rate)
        types.add(s.manifest.get("robot_type"))
        close_dir = (s.manifest.get("jaw") or {}).get("close_dir")
        control_hz = 1.0 / control_period_s(s.manifest)
        traces.append(
            EpisodeTrace(
                episode_index=i,
                fps=control_hz,
                state=state,
                action=action,
                close_dir=float(close_dir) if close_dir is not None else None,
                manifest={**s.manifest, "session": p.name, "loop_hz": rate},
            )
        )
    info = DatasetInfo(
        root=root,
        repo_id=f"sidecar/{root.name}",
        robot_type=types.pop() if len(types) == 1 else None,
        fps=float(np.median([t.fps for t in traces])),
        total_episodes=len(traces),
        state_names=sorted({n for t in traces for n in t.state}),
        action_names=sorted({n for t in traces for n in t.action}),
    )
    return info, traces, found
