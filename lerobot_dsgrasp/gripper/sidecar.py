"""The telemetry sidecar: what a dsgrasp robot saw and did, tick by tick, beside any dataset.

Inside LeRobot's own CLIs only `observation.state` floats and images reach a dataset, and a
policy must only see the joint positions; so the controller's telemetry (and the simulation's
ground truth) goes here instead, written by the robot itself, whatever loop drives it
(lerobot-record, lerobot-rollout, lerobot-replay, a script). `dsgrasp-audit` finds each dataset
episode's ticks again by the exact float32 (observation.state, action) sequence
(`lerobot_dsgrasp.audit.telemetry`).

Layout: one folder per robot session (connect -> disconnect) under a root (`telemetry_dir`,
default `default_root()`: `$HF_LEROBOT_HOME/dsgrasp_telemetry`, beside LeRobot's datasets):

    <root>/<YYYYmmdd-HHMMSS-ffffff>_<robot type>_<id>_<pid>/
        manifest.json    robot type and id, the full robot config (controller and jaw
                         mapping included), package version, start time, the feature names
        ticks_000.bin    one JSON header line (its columns), then fixed-size binary records

A record is one tick, written and flushed when the robot's `send_action` returns (or, for an
observation no action followed, when the next observation comes): tick index, monotonic
time, which halves it holds (bit 0 observation, bit 1 action), the float32 state values
`get_observation` returned (the robot's float features, in their declared order: the
dataset's order), the float32 action values `send_action` received (NaN for a key it did
not get), and every telemetry float (float64) the robot reported at that observation. The
file is append-only and flushed every tick, so a killed process keeps every tick written
so far; a torn last record is dropped by the reader. No finalize step exists. When the set
of telemetry keys changes mid-session (the gate reports what it reports), the next records go
to ticks_001.bin with their own header.

Plain Python and numpy: no lerobot, no mujoco (the robots, the processor step and the audit
all use it).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

FORMAT = "dsgrasp-telemetry"
VERSION = 1
MAGIC = b"DSGT1 "
MANIFEST = "manifest.json"
HAS_OBS, HAS_ACTION = 1, 2
ROOT_DIRNAME = "dsgrasp_telemetry"


def default_root() -> Path:
    """`$HF_LEROBOT_HOME/dsgrasp_telemetry`, with LeRobot's own fallback for HF_LEROBOT_HOME
    ($HF_HOME/lerobot, by default ~/.cache/huggingface/lerobot), read at call time."""
    home = os.environ.get("HF_LEROBOT_HOME")
    if not home:
        hf = os.environ.get("HF_HOME") or os.path.join(
            os.environ.get("XDG_CACHE_HOME", "~/.cache"), "huggingface"
        )
        home = os.path.join(os.path.expandvars(os.path.expanduser(hf)), "lerobot")
    return Path(home).expanduser() / ROOT_DIRNAME


def resolve_root(telemetry_dir: str | os.PathLike | None) -> Path:
    return default_root() if telemetry_dir in (None, "") else Path(telemetry_dir).expanduser()


def _dtype(n_state: int, n_action: int, n_tel: int) -> np.dtype:
    return np.dtype(
        [
            ("tick", "<i8"),
            ("t", "<f8"),
            ("flags", "<u1"),
            ("state", "<f4", (n_state,)),
            ("action", "<f4", (n_action,)),
            ("telemetry", "<f8", (n_tel,)),
        ]
    )


class SidecarWriter:
    """One robot session's sidecar. `observe` after each get_observation, `act` after each
    send_action, `close` at disconnect."""

    def __init__(
        self,
        root: str | os.PathLike | None,
        *,
        robot_type: str,
        robot_id: str | None,
        state_names: list[str],
        action_names: list[str],
        manifest: dict,
    ):
        self.root = resolve_root(root)
        self.state_names = list(state_names)
        self.action_names = list(action_names)
        self._action_index = {k: i for i, k in enumerate(self.action_names)}
        stamp = time.strftime("%Y%m%d-%H%M%S") + f"-{time.time_ns() // 1000 % 1_000_000:06d}"
        safe_id = "".join(c if c.isalnum() or c in "-_." else "_" for c in str(robot_id or "none"))
        base = f"{stamp}_{robot_type}_{safe_id}_{os.getpid()}"
        self.root.mkdir(parents=True, exist_ok=True)
        for n in range(1000):
            path = self.root / (base if n == 0 else f"{base}.{n}")
            try:
                path.mkdir()
                break
            except FileExistsError:
                continue
        else:  # pragma: no cover - a thousand sessions in one microsecond
            raise FileExistsError(f"cannot create a session folder under {self.root}")
        self.path = path
        doc = {
            "format": FORMAT,
            "version": VERSION,
            "robot_type": robot_type,
            "robot_id": robot_id,
            "start_time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "start_unix_s": time.time(),
            "pid": os.getpid(),
            "state_names": self.state_names,
            "action_names": self.action_names,
            **manifest,
        }
        tmp = path / (MANIFEST + ".tmp")
        tmp.write_text(json.dumps(doc, indent=2, default=str, allow_nan=True))
        os.replace(tmp, path / MANIFEST)
        self._file = None
        self._file_index = -1
        self._tel_keys: tuple[str, ...] | None = None
        self._rec: np.ndarray | None = None
        self._tick = 0
        self._pending: tuple[np.ndarray, dict, float] | None = None
        self._nan_action = np.full(len(self.action_names), np.nan, dtype=np.float32)
        self._nan_state = np.full(len(self.state_names), np.nan, dtype=np.float32)
        self.closed = False

    # -- per tick ----------------------------------------------------------------------------
    def observe(self, obs: dict, telemetry: dict[str, float]) -> None:
        """This tick's observation (the robot's float features) and its telemetry."""
        if self.closed:
            return
        if self._pending is not None:  # an observation that no action followed
            self._write(*self._pending, None, True)
        state = np.fromiter(
            (obs.get(k, math.nan) for k in self.state_names), np.float32, len(self.state_names)
        )
        self._pending = (state, dict(telemetry), time.monotonic())

    def act(self, action: dict) -> None:
        """The action dict send_action received (before the robot changed anything)."""
        if self.closed:
            return
        values = self._nan_action.copy()
        index = self._action_index
        for k, v in action.items():
            i = index.get(k)
            if i is not None:
                with contextlib.suppress(TypeError, ValueError):  # not a number: stays NaN
                    values[i] = v
        if self._pending is None:  # an action without a fresh observation (a teardown move)
            self._write(self._nan_state, {}, time.monotonic(), values, False)
        else:
            state, tel, t = self._pending
            self._pending = None
            self._write(state, tel, t, values, True)

    def close(self) -> None:
        if self.closed:
            return
        if self._pending is not None:
            self._write(*self._pending, None, True)
            self._pending = None
        if self._file is not None:
            self._file.close()
            self._file = None
        self.closed = True

    # -- records -----------------------------------------------------------------------------
    def _open(self, keys: tuple[str, ...]) -> None:
        if self._file is not None:
            self._file.close()
        self._file_index += 1
        self._tel_keys = keys
        dtype = _dtype(len(self.state_names), len(self.action_names), len(keys))
        header = {
            "format": FORMAT,
            "version": VERSION,
            "state_names": self.state_names,
            "action_names": self.action_names,
            "telemetry_names": list(keys),
            "dtype": dtype.descr,
            "itemsize": dtype.itemsize,
        }
        path = self.path / f"ticks_{self._file_index:03d}.bin"
        self._file = open(path, "ab")  # noqa: SIM115 - kept open for the session
        self._file.write(MAGIC + json.dumps(header).encode() + b"\n")
        self._file.flush()
        self._rec = np.zeros(1, dtype=dtype)

    def _write(self, state, telemetry: dict, t: float, action, has_obs: bool) -> None:
        keys = self._tel_keys
        if telemetry:
            new = tuple(telemetry)
            if new != keys and (keys is None or set(new) != set(keys)):
                self._open(new)
                keys = new
        elif keys is None:
            self._open(())
            keys = ()
        rec = self._rec[0]
        rec["tick"] = self._tick
        rec["t"] = t
        flags = HAS_OBS if has_obs else 0
        if action is not None:
            flags |= HAS_ACTION
            rec["action"] = action
        else:
            rec["action"] = self._nan_action
        rec["flags"] = flags
        rec["state"] = state
        if keys:
            rec["telemetry"] = [telemetry.get(k, math.nan) for k in keys]
        self._file.write(self._rec.tobytes())
        self._file.flush()
        self._tick += 1


# -- reading ---------------------------------------------------------------------------------
class SidecarError(ValueError):
    """A sidecar folder or file cannot be read; the message says which and why."""


@dataclass
class Session:
    """One session read back: its manifest and all its ticks, in order."""

    path: Path
    manifest: dict
    state_names: list[str]
    action_names: list[str]
    tick: np.ndarray  # (n,) int64
    t: np.ndarray  # (n,) monotonic seconds
    flags: np.ndarray  # (n,) uint8
    state: np.ndarray  # (n, n_state) float32
    action: np.ndarray  # (n, n_action) float32
    telemetry: dict[str, np.ndarray] = field(default_factory=dict)  # float64, NaN where absent
    torn_bytes: int = 0  # bytes of a torn last record, dropped

    def __len__(self) -> int:
        return len(self.tick)

    @property
    def complete(self) -> np.ndarray:
        """Rows that hold both an observation and the action that followed it (a loop tick;
        only such ticks can be dataset frames)."""
        both = HAS_OBS | HAS_ACTION
        return (self.flags & both) == both


def is_session(path: Path) -> bool:
    return (path / MANIFEST).is_file()


def find_sessions(root: str | os.PathLike) -> list[Path]:
    """The session folders at root: root itself if it is one, else its children (and their
    children, for a root holding per-robot folders), sorted by name (= start time)."""
    root = Path(root).expanduser()
    if is_session(root):
        return [root]
    if not root.is_dir():
        return []
    found = [p.parent for p in root.glob(f"*/{MANIFEST}")]
    found += [p.parent for p in root.glob(f"*/*/{MANIFEST}")]
    return sorted(set(found), key=lambda p: p.name)


def read_manifest(path: str | os.PathLike) -> dict:
    path = Path(path)
    try:
        return json.loads((path / MANIFEST).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise SidecarError(f"{path / MANIFEST}: cannot read the session manifest ({e})") from None


def _read_ticks_file(path: Path) -> tuple[dict, np.ndarray, int]:
    raw = path.read_bytes()
    if not raw.startswith(MAGIC):
        raise SidecarError(f"{path}: not a dsgrasp telemetry file (no {MAGIC!r} header)")
    end = raw.find(b"\n")
    if end < 0:
        return {}, np.zeros(0), 0  # killed while writing the header: no ticks yet
    try:
        header = json.loads(raw[len(MAGIC) : end])
    except json.JSONDecodeError as e:
        raise SidecarError(f"{path}: corrupt header ({e})") from None
    dtype = _dtype(
        len(header["state_names"]), len(header["action_names"]), len(header["telemetry_names"])
    )
    body = memoryview(raw)[end + 1 :]
    n = len(body) // dtype.itemsize
    torn = len(body) - n * dtype.itemsize
    records = np.frombuffer(body[: n * dtype.itemsize], dtype=dtype, count=n)
    return header, records, torn


def read_session(path: str | os.PathLike) -> Session:
    """A session folder read back (all its ticks files, in order)."""
    path = Path(path)
    manifest = read_manifest(path)
    state_names = list(manifest.get("state_names", []))
    action_names = list(manifest.get("action_names", []))
    parts, torn = [], 0
    for f in sorted(path.glob("ticks_*.bin")):
        header, records, n_torn = _read_ticks_file(f)
        torn += n_torn
        if header:
            if header["state_names"] != state_names or header["action_names"] != action_names:
                raise SidecarError(f"{f}: its columns differ from {path / MANIFEST}")
            parts.append((header["telemetry_names"], records))
    n = sum(len(r) for _, r in parts)
    keys: list[str] = []
    for names, _ in parts:
        keys += [k for k in names if k not in keys]
    tel = {k: np.full(n, np.nan) for k in keys}
    tick = np.empty(n, np.int64)
    t = np.empty(n)
    flags = np.empty(n, np.uint8)
    state = np.empty((n, len(state_names)), np.float32)
    action = np.empty((n, len(action_names)), np.float32)
    i = 0
    for names, r in parts:
        j = i + len(r)
        tick[i:j], t[i:j], flags[i:j] = r["tick"], r["t"], r["flags"]
        state[i:j] = r["state"].reshape(len(r), len(state_names))
        action[i:j] = r["action"].reshape(len(r), len(action_names))
        values = r["telemetry"].reshape(len(r), len(names))
        for c, k in enumerate(names):
            tel[k][i:j] = values[:, c]
        i = j
    return Session(
        path, manifest, state_names, action_names, tick, t, flags, state, action, tel, torn
    )
