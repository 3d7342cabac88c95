"""A sweep's results folder: the append-only `trials.jsonl` a sweep resumes from, the saved
traces, the trial keys, and the fingerprint of the code that computed each trial.

Trials are identified by a hash of their full `TrialConfig` (minus `record_trace`, which does
not change the numbers), so a resumed sweep redoes nothing and a changed grid only runs the
new points.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import lerobot_dsgrasp
from lerobot_dsgrasp.sim.trial_config import TrialConfig

TRIALS_JSONL = "trials.jsonl"
TRIALS_CSV = "trials.csv"
TRACE_DIR = "traces"
CONFIG_YAML = "sweep_config.yaml"


# The TrialConfig fields every trial key hashes: those it had when results folders started to
# be kept. A field added since is hashed only when a trial sets it off its default, so a new
# field whose default keeps today's trial (miscalibration, realism, ...) changes no existing
# key, and every results folder on disk still resumes.
KEYED_FIELDS = frozenset(
    [
        "method",
        "epsilon_pct",
        "k_n_per_m",
        "diameter_mm",
        "seed",
        "effort_preset",
        "v_close_mm_s",
        "v_persist_mm_s",
        "hold_law",
        "baseline",
        "risk",
        "model_path",
        "k_min_n_per_m",
        "k_max_n_per_m",
        "f_th_effort",
        "allow_below_floor",
        "kp_mm_s_per_pct",
        "v_slow_mm_s",
        "noise_margin_sigma",
        "cube_mass_kg",
        "friction",
        "table_friction",
        "opening_mm",
        "timeout_ticks",
        "hold_ticks",
        "lift_height_mm",
        "lift_ticks",
        "top_hold_ticks",
        "damage_strain_pct",
        "damage_ticks",
        "slip_tolerance_mm",
        "settled_speed_mm_s",
    ]
)


def _defaults() -> dict[str, Any]:
    out = {}
    for f in dataclasses.fields(TrialConfig):
        if f.default is not dataclasses.MISSING:
            out[f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            out[f.name] = f.default_factory()
    return out


_DEFAULTS = _defaults()


def trial_key(tc: TrialConfig) -> str:
    """A stable id of a trial's configuration (record_trace excluded: it changes no number;
    fields newer than KEYED_FIELDS only when set off their default)."""
    d = dataclasses.asdict(tc)
    d.pop("record_trace", None)
    for name in [n for n in d if n not in KEYED_FIELDS]:
        if name in _DEFAULTS and d[name] == _DEFAULTS[name]:
            del d[name]
    blob = json.dumps(d, sort_keys=True, default=repr)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


class ResultStore:
    """Append-only JSONL of finished trials; tolerant of a torn last line from a hard kill."""

    def __init__(self, out_dir: Path):
        self.out_dir = out_dir
        self.path = out_dir / TRIALS_JSONL
        self.trace_dir = out_dir / TRACE_DIR
        self._torn_tail = False
        self._file = None

    def load(self) -> dict[str, dict[str, Any]]:
        rows: dict[str, dict[str, Any]] = {}
        if not self.path.exists():
            return rows
        text = self.path.read_text()
        # a kill mid-write leaves no final newline; the next append must not extend that line
        self._torn_tail = bool(text) and not text.endswith("\n")
        for line in text.splitlines():
            line = line.strip()
            if not line:
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut short by a kill; that trial simply runs again
            rows[row["key"]] = row
        return rows

    def drop_torn_tail(self) -> bool:
        """Mend a last line a kill cut short (no final newline): a whole row gets its newline,
        a fragment is cut off, so the file holds whole rows only (that trial runs again).
        True if the file was changed. A sweep calls it before resuming; load() alone reads."""
        if not self.path.exists():
            return False
        data = self.path.read_bytes()
        if not data or data.endswith(b"\n"):
            return False
        cut = data.rfind(b"\n") + 1
        try:
            row = json.loads(data[cut:])
            whole = isinstance(row, dict) and "key" in row
        except ValueError:
            whole = False
        with self.path.open("r+b") as f:
            if whole:
                f.seek(0, 2)
                f.write(b"\n")
            else:
                f.truncate(cut)
        self._torn_tail = False
        return True

    def append(self, row: dict[str, Any]) -> None:
        # One line per trial, handed to the OS at once: a killed or interrupted sweep keeps
        # every finished trial. No fsync: it guards only against power loss and costs ~4 ms a
        # trial here, which a 2000-trial sweep would feel.
        lead = "\n" if self._torn_tail else ""
        if self._file is not None:
            self._file.write(lead + json.dumps(row) + "\n")
            self._file.flush()
        else:
            with self.path.open("a") as f:
                f.write(lead + json.dumps(row) + "\n")
        self._torn_tail = False

    @contextmanager
    def appending(self) -> Iterator[None]:
        """Keep the JSONL open while a sweep runs (each row still reaches the OS at once)."""
        self._file = self.path.open("a")
        try:
            yield
        finally:
            self._file.close()
            self._file = None

    def trace_path(self, key: str) -> Path:
        return self.trace_dir / f"{key}.npz"

    def save_trace(self, key: str, trace: dict[str, np.ndarray]) -> None:
        self.trace_dir.mkdir(parents=True, exist_ok=True)
        tmp = self.trace_dir / f"{key}.tmp.npz"
        try:
            np.savez_compressed(tmp, **{k: np.asarray(v) for k, v in trace.items()})
            tmp.replace(self.trace_path(key))
        except BaseException:  # Ctrl-C mid-write included: no half file left behind
            tmp.unlink(missing_ok=True)
            raise

    def reset(self) -> None:
        self.path.unlink(missing_ok=True)
        if self.trace_dir.exists():
            for p in self.trace_dir.glob("*.npz"):
                p.unlink()


# What decides a trial's numbers: every module of control/ and sim/ but these. The studies
# package (grids, results folder, reports, the paper's numbers) is outside both folders, so
# editing it keeps results fresh; and the analytic plant runs in no trial.
PHYSICS_PACKAGES = ("sim", "control")
NOT_PHYSICS = {"sim": frozenset({"plant.py"})}


def physics_files() -> list[Path]:
    """The source files `code_fingerprint` hashes, in hashing order."""
    root = Path(lerobot_dsgrasp.__file__).resolve().parent
    files = []
    for sub in PHYSICS_PACKAGES:
        for path in sorted((root / sub).glob("*.py")):
            if path.name not in NOT_PHYSICS.get(sub, ()):
                files.append(path)
    return files


def model_files() -> list[Path]:
    """The vendored SO-101 model's files (MJCF, meshes), which decide a trial's numbers too."""
    root = Path(lerobot_dsgrasp.__file__).resolve().parent / "sim" / "assets"
    return sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in (".xml", ".stl"))


def code_fingerprint() -> str:
    """Hash of what decides a trial's numbers: the simulation and control source, the
    vendored SO-101 model and the MuJoCo version (a 3.x and a 4.x row differ, by 1e-5 in a
    paper trial and by whole outcomes in some realistic ones: docs/results.md, MuJoCo 4).

    Stored with every trial; a resumed sweep counts the trials on disk that another version
    of that code computed, so an upgrade never mixes results silently.
    """
    h = hashlib.sha1()
    for path in physics_files():
        h.update(path.name.encode())
        h.update(path.read_bytes())
    for path in model_files():
        h.update(path.name.encode())
        h.update(path.read_bytes())
    h.update(f"mujoco {mujoco.__version__}".encode())
    return h.hexdigest()[:12]


def iter_rows(path: Path) -> Iterable[dict[str, Any]]:
    """Rows of a results folder's JSONL (for notebooks and the benchmark)."""
    return ResultStore(path).load().values()
