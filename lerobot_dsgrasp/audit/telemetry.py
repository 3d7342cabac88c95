"""The controller telemetry of a dataset's episodes, from the robot's telemetry sidecar.

A dataset recorded with the defaults holds only the six joint positions in
`observation.state`; the telemetry the audit needs (`gripper.effort`, `dsgrasp.*`, the
simulation's ground truth) is in the sidecar the robot wrote (`lerobot_dsgrasp.gripper.sidecar`).
Each episode is found there by its exact float32 sequence of (`observation.state`, `action`)
pairs: the values a frame stores are the values the robot returned and received in one tick.
Only ticks holding both an observation and the action that followed it are searched, in
order, so robot ticks that are not frames (a reset loop, a re-recorded episode,
lerobot-rollout's warm-up observation and its return to the initial position, other
datasets recorded in the same session) never confuse the match: an episode's frames are
consecutive such ticks. An episode that matches nowhere, or at more than one place (two
identical recordings of a deterministic simulation), is refused by name.

Older datasets (and `telemetry_in_state: true` ones) carry the controller telemetry in
`observation.state` itself; they are audited from there, and a sidecar, when one matches,
only adds what the state lacks (the ground truth). A copy written by `dsgrasp-attach`
(`attach_to_copy`) carries it as its own feature, `dsgrasp.telemetry`, and needs no sidecar.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.gripper.sidecar import (
    Session,
    SidecarError,
    find_sessions,
    read_manifest,
    read_session,
    resolve_root,
)

from .dataset import MANIFESTS, DatasetError, DatasetInfo, EpisodeTrace
from .episode import REQUIRED_KEYS


@dataclass
class Match:
    episode: int
    session: Path
    first_tick: int
    last_tick: int
    rate_hz: float  # the loop rate of these ticks, from the robot's monotonic clock
    # the slowest tick's own rate (1 / its interval): what LeRobot's "running slower" warning
    # prints tick by tick, while rate_hz is the episode's frames over its duration
    slowest_hz: float = float("nan")


@dataclass
class TelemetrySource:
    """Where the audited telemetry came from."""

    kind: str  # "observation.state" | "dsgrasp.telemetry" (an attached copy) | "sidecar"
    root: Path | None = None
    sessions_searched: int = 0
    matches: list[Match] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def describe(self) -> str:
        if self.kind != "sidecar":
            extra = f" (+ ground truth from {len(self.matches)} sidecar match(es))"
            return f"telemetry from {self.kind}" + (extra if self.matches else "")
        sessions = sorted({m.session.name for m in self.matches})
        rates = [m.rate_hz for m in self.matches if np.isfinite(m.rate_hz)]
        slow = [m.slowest_hz for m in self.matches if np.isfinite(m.slowest_hz)]
        rate = f", loop {min(rates):.1f}-{max(rates):.1f} Hz" if rates else ""
        if rates and slow:
            rate += f" (frames over time; slowest tick {min(slow):.1f} Hz)"
        return (
            f"telemetry from the sidecar: {len(self.matches)} episode(s) aligned in "
            f"{len(sessions)} session(s) under {self.root} ({', '.join(sessions)}{rate})"
        )


def _rows_as_keys(values: np.ndarray) -> np.ndarray:
    """Each float32 row as one opaque value: rows compare equal iff every bit is equal."""
    values = np.ascontiguousarray(values, dtype=np.float32)
    return values.view(np.dtype((np.void, 4 * values.shape[1]))).ravel()


def _episode_keys(trace: EpisodeTrace, state_names, action_names) -> np.ndarray:
    cols = [trace.state[n] for n in state_names] + [trace.action[n] for n in action_names]
    # The dataset stored float32; load_dataset widened it to float64 exactly, so this is exact.
    return _rows_as_keys(np.stack(cols, axis=1).astype(np.float32))


class _Candidate:
    """One session's searchable ticks in the dataset's columns."""

    def __init__(self, session: Session, state_names, action_names):
        s_idx = [session.state_names.index(n) for n in state_names]
        a_idx = [session.action_names.index(n) for n in action_names]
        self.session = session
        self.rows = np.flatnonzero(session.complete)
        values = np.concatenate(
            [session.state[self.rows][:, s_idx], session.action[self.rows][:, a_idx]], axis=1
        )
        self.keys = _rows_as_keys(values)

    def find(self, episode: np.ndarray) -> list[int]:
        """Start positions (into self.rows) where the episode's rows occur consecutively."""
        n = len(episode)
        if n == 0 or n > len(self.keys):
            return []
        starts = np.flatnonzero(self.keys[: len(self.keys) - n + 1] == episode[0])
        return [int(c) for c in starts if np.array_equal(self.keys[c : c + n], episode)]


def _compatible(manifest: dict, info: DatasetInfo) -> bool:
    if info.robot_type and manifest.get("robot_type") not in (None, info.robot_type):
        return False
    state, action = set(manifest.get("state_names", [])), set(manifest.get("action_names", []))
    return set(info.state_names) <= state and set(info.action_names) <= action


def has_state_telemetry(info: DatasetInfo) -> bool:
    """The dataset carries the controller telemetry itself: in observation.state
    (telemetry_in_state, older datasets) or as the dsgrasp.telemetry feature (dsgrasp-attach)."""
    return all(k in info.state_names or k in info.telemetry_names for k in REQUIRED_KEYS)


def attach_telemetry(
    info: DatasetInfo, traces: list[EpisodeTrace], telemetry_dir: str | Path | None = None
) -> tuple[list[EpisodeTrace], TelemetrySource]:
    """The episodes with their controller telemetry, from observation.state or the sidecar.

    telemetry_dir: a sidecar root (default: the robots' default root) or one session folder.
    Raises DatasetError, naming the episode, when the telemetry cannot be found uniquely.
    """
    root = resolve_root(telemetry_dir)
    in_state = has_state_telemetry(info)
    kind = "dsgrasp.telemetry" if info.telemetry_names else "observation.state"
    if in_state and tm.TRUE_STRAIN in info.state_names + info.telemetry_names:
        return traces, TelemetrySource(kind)  # an old or attached dataset: all there
    if not info.action_names:
        if in_state:
            return traces, TelemetrySource(kind)
        raise DatasetError(
            f"{info.root}: no 'action' feature, so its episodes cannot be aligned to the "
            "robot's telemetry sidecar (the match is on observation.state and action)"
        )
    sessions = [p for p in find_sessions(root) if _compatible(_manifest_or_none(p), info)]
    if not sessions and not in_state:
        raise DatasetError(_no_sidecar_message(info, root, telemetry_dir))

    found: dict[int, list[tuple[_Candidate, int]]] = {t.episode_index: [] for t in traces}
    episode_keys = {
        t.episode_index: _episode_keys(t, info.state_names, info.action_names) for t in traces
    }
    kept: list[_Candidate] = []
    for path in sessions:
        try:
            cand = _Candidate(read_session(path), info.state_names, info.action_names)
        except (SidecarError, OSError, ValueError) as e:
            raise DatasetError(f"telemetry sidecar {path}: {e}") from None
        hit = False
        for ep, keys in episode_keys.items():
            for start in cand.find(keys):
                found[ep].append((cand, start))
                hit = True
        if hit:
            kept.append(cand)

    source = TelemetrySource(kind if in_state else "sidecar", root, sessions_searched=len(sessions))
    # Identical runs in several sessions: keep the session whose command line recorded into
    # this dataset, where one does.
    for ep, hits in found.items():
        if len({id(c) for c, _ in hits}) > 1:
            own = [(c, st) for c, st in hits if _recorded_into(c.session.manifest, info.root)]
            if own:
                found[ep] = own
    order = {id(c): i for i, c in enumerate(kept)}  # sessions in start-time order
    chosen, by_order = _resolve_in_recording_order(
        found, order, {t.episode_index: len(t) for t in traces}
    )
    if by_order:
        source.notes.append(
            "some episodes' frames occur more than once in the sidecar (identical runs of a "
            "deterministic simulation); each was placed by recording order (episode after "
            "episode, session after session)"
        )
    out = []
    for trace in traces:
        ep = trace.episode_index
        hits = found[ep]
        if ep not in chosen:
            if in_state:  # the sidecar only adds the ground truth: audit without it
                if hits:
                    source.notes.append(f"episode {ep}: {len(hits)} sidecar matches, not used")
                out.append(trace)
                continue
            raise DatasetError(_refusal(trace, hits, root, len(sessions)))
        cand, start = chosen[ep]
        rows = cand.rows[start : start + len(trace)]
        s = cand.session
        added = {k: v[rows] for k, v in s.telemetry.items() if k not in trace.state}
        close_dir = (s.manifest.get("jaw") or {}).get("close_dir")
        out.append(
            dataclasses.replace(
                trace,
                state={**trace.state, **added},
                close_dir=float(close_dir) if close_dir is not None else trace.close_dir,
                manifest={**s.manifest, "session": s.path.name},
            )
        )
        span = float(s.t[rows[-1]] - s.t[rows[0]])
        rate = (len(rows) - 1) / span if len(rows) > 1 and span > 0 else float("nan")
        dt = np.diff(s.t[rows])
        slowest = 1.0 / float(dt.max()) if dt.size and dt.max() > 0 else float("nan")
        source.matches.append(
            Match(ep, s.path, int(s.tick[rows[0]]), int(s.tick[rows[-1]]), rate, slowest)
        )
    return out, source


def _resolve_in_recording_order(found: dict, order: dict, lengths: dict) -> tuple[dict, bool]:
    """The run of ticks of each episode: its only match, or, where an episode's frames occur
    more than once, the only one consistent with recording order (episode k + 1's ticks come
    after episode k's, in the same session or a later one). Returns ({episode: (candidate,
    start)} for the episodes so determined, whether the order was needed). An episode left out
    is ambiguous (or unmatched); a dataset whose episodes are not in recording order (merged
    from others) keeps only its unique matches."""
    chosen = {ep: hits[0] for ep, hits in found.items() if len(hits) == 1}
    if all(len(hits) <= 1 for hits in found.values()):
        return chosen, False
    chain = [ep for ep in sorted(found) if found[ep]]

    def first(ep, hit):
        cand, start = hit
        return (order[id(cand)], start)

    def after(ep, hit):
        cand, start = hit
        return (order[id(cand)], start + lengths[ep])

    def counts(seq, fits):
        # assignments of the episodes before (in seq order) compatible with each hit, capped at 2
        out = []
        for i, ep in enumerate(seq):
            if i == 0:
                out.append([1] * len(found[ep]))
                continue
            prev, before = seq[i - 1], list(zip(found[seq[i - 1]], out[-1], strict=True))
            out.append(
                [min(2, sum(c for h2, c in before if fits(prev, h2, ep, h))) for h in found[ep]]
            )
        return out

    fwd = counts(chain, lambda p, hp, e, h: after(p, hp) <= first(e, h))
    bwd = counts(chain[::-1], lambda p, hp, e, h: after(e, h) <= first(p, hp))[::-1]
    if not any(fwd[-1]):
        return chosen, False  # not in recording order: only the unique matches stand
    for i, ep in enumerate(chain):
        used = [h for h, f, b in zip(found[ep], fwd[i], bwd[i], strict=True) if f and b]
        if len(used) == 1:
            chosen[ep] = used[0]
    return chosen, True


def _recorded_into(manifest: dict, root: Path) -> bool:
    """Whether the session's command line wrote the dataset at root (--dataset.root, or
    --dataset.repo_id under HF_LEROBOT_HOME, resolved as that process saw them)."""
    cwd = Path(manifest.get("cwd") or ".")
    home = manifest.get("hf_lerobot_home")
    root = Path(root).resolve()
    for arg in manifest.get("argv") or []:
        key, _, value = str(arg).partition("=")
        if key == "--dataset.root" and value:
            where = Path(value).expanduser()
            if (where if where.is_absolute() else cwd / where).resolve() == root:
                return True
        elif (
            key == "--dataset.repo_id"
            and value
            and home
            and (Path(home).expanduser() / value).resolve() == root
        ):
            return True
    return False


def _manifest_or_none(path: Path) -> dict:
    try:
        return read_manifest(path)
    except SidecarError:
        return {"robot_type": "?", "state_names": [], "action_names": []}


def _no_sidecar_message(info: DatasetInfo, root: Path, telemetry_dir) -> str:
    missing = [k for k in REQUIRED_KEYS if k not in info.state_names]
    where = "the default root" if telemetry_dir in (None, "") else "--telemetry_dir"
    return (
        f"{info.root}: observation.state holds {', '.join(info.state_names)} and lacks the "
        f"controller telemetry ({', '.join(missing)}), and no telemetry sidecar of a "
        f"{info.robot_type or 'matching'} robot with these features is under {root} ({where}). "
        "A dsgrasp robot writes one per session (robot fields telemetry_sidecar, default true, "
        "and telemetry_dir): pass --telemetry_dir=<the robot's telemetry_dir>. A dataset of a "
        "plain so101_follower has none: use the replay audit (--replay.enabled=true)."
    )


def _refusal(trace: EpisodeTrace, hits, root: Path, n_sessions: int) -> str:
    ep, n = trace.episode_index, len(trace)
    if not hits:
        return (
            f"episode {ep}: its {n} frames (observation.state, action) match no run of "
            f"consecutive robot ticks in the {n_sessions} telemetry session(s) under {root}; "
            "was it recorded with telemetry_sidecar=false, or into another --telemetry_dir?"
        )
    where = "; ".join(
        f"{c.session.path.name} ticks {int(c.session.tick[c.rows[s]])}-"
        f"{int(c.session.tick[c.rows[s + n - 1]])}"
        for c, s in hits[:5]
    )
    return (
        f"episode {ep}: its {n} frames match {len(hits)} runs of robot ticks ({where}), so "
        "its telemetry cannot be told apart (identical recordings, e.g. a deterministic "
        "simulation run twice with the same seed, or an arm that did not move). Point "
        "--telemetry_dir at the one session folder that recorded it."
    )


def attach_to_copy(
    root: str | Path,
    output_dir: str | Path,
    repo_id: str | None = None,
    telemetry_dir: str | Path | None = None,
) -> tuple[Path, list[str], TelemetrySource]:
    """Write a copy of the dataset at root with its sidecar telemetry as the feature
    `dsgrasp.telemetry` (float32, one named column per telemetry key), through LeRobot's
    dataset tools (`add_features`). observation.state is unchanged; policies never read the
    new feature. Returns (the copy's root, the column names, where the telemetry came from)."""
    from lerobot.datasets.dataset_tools import add_features
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from .dataset import TELEMETRY, load_dataset

    out = Path(output_dir).expanduser().resolve()
    if out.exists():
        raise DatasetError(f"output_dir={str(out)!r} exists; choose a new folder for the copy")
    info, traces = load_dataset(root, repo_id)
    if info.telemetry_names:
        raise DatasetError(f"{info.root} already has a {TELEMETRY!r} feature")
    traces, source = attach_telemetry(info, traces, telemetry_dir)
    keys = sorted({k for t in traces for k in t.state} - set(info.state_names))
    if not keys:
        raise DatasetError(f"{info.root}: no telemetry beyond observation.state to attach")
    table = {
        t.episode_index: np.stack(
            [t.state.get(k, np.full(len(t), np.nan)) for k in keys], axis=1
        ).astype(np.float32)
        for t in traces
    }

    def value(row, episode, frame):
        return table[int(episode)][int(frame)]

    ds = LeRobotDataset(info.repo_id, root=info.root, video_backend="pyav")
    add_features(
        ds,
        {TELEMETRY: (value, {"dtype": "float32", "shape": [len(keys)], "names": keys})},
        output_dir=out,
        repo_id=f"{info.repo_id}_telemetry",
    )
    write_manifests(out, traces)
    return out, keys, source


def write_manifests(root: Path, traces: list[EpisodeTrace]) -> None:
    """The recording robots' session manifests (jaw mapping, config) beside a copy's
    metadata, so the copy is audited with the robot's jaw mapping and settings too."""
    import json

    sessions, episodes = {}, {}
    for t in traces:
        if t.manifest:
            name = t.manifest.get("session") or f"episode_{t.episode_index}"
            sessions[name] = t.manifest
            episodes[str(t.episode_index)] = name
    if sessions:
        path = Path(root) / MANIFESTS
        path.write_text(json.dumps({"sessions": sessions, "episodes": episodes}, indent=1))
