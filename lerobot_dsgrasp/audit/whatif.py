"""'What if' for a recorded grasp: re-run the control core on its recorded samples.

The recorded jaw gap and effort of a grasp are fed, tick by tick from the grasp's first
frame, to a controller built from another configuration (k_min, alpha, epsilon, threshold,
...). This is open loop: the recorded trajectory came from the original controller, so the
samples after the what-if controller would have stopped are not what it would have seen, and
where it would have kept closing past the end of the recorded close, the recording cannot
say how far. The result states which of these applies.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import asdict, dataclass

import numpy as np

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.control.detector_config import MAX_EFFORT, MAX_SPEED_MM_S, MAX_STIFFNESS
from lerobot_dsgrasp.control.spec import EPSILON_MAX
from lerobot_dsgrasp.control.validation import (
    check_finite,
    check_types,
    require_in_range,
    require_int_in_range,
    require_optional,
    rooted,
)
from lerobot_dsgrasp.gripper import telemetry as tm

from .dataset import EpisodeTrace
from .episode import GraspAudit

OPEN_LOOP_NOTE = (
    "open loop: the recorded jaw trajectory came from the original controller; a what-if "
    "stop is where the new controller would have stopped on that trajectory, and its samples "
    "after a stop the original did not make are not what it would have seen"
)


@dataclass
class WhatIfConfig:
    """Overrides of the recorded controller settings; unset (None) keeps the recorded value.

    The what-if controller is checked against its certified floor as the robot checks its own
    config: below it the audit refuses with the robot's message, unless allow_below_floor
    (then it warns and replays anyway, as the robot would run).
    """

    epsilon_pct: float | None = None
    k_min_n_per_m: float | None = None
    alpha: float | None = None
    threshold: float | None = None  # detector.threshold, effort units
    n_persist: int | None = None
    kp_mm_s_per_pct: float | None = None
    allow_below_floor: bool = False

    def __post_init__(self) -> None:
        check_types(self, WhatIfConfig, "what_if.")
        # the bounds of the controller config each overrides (control/config.py)
        for name, high, unit in (
            ("epsilon_pct", EPSILON_MAX * 100, "%"),
            ("k_min_n_per_m", MAX_STIFFNESS, "N/m"),
            ("alpha", MAX_EFFORT, "effort units per newton"),
            ("threshold", MAX_EFFORT, "effort units"),
            ("kp_mm_s_per_pct", MAX_SPEED_MM_S, "mm/s per %"),
        ):
            require_optional(
                require_in_range, f"what_if.{name}", getattr(self, name), 0.0, high, unit
            )
        require_optional(require_int_in_range, "what_if.n_persist", self.n_persist, 1, 100)
        check_finite(self, WhatIfConfig, "what_if.")

    @property
    def enabled(self) -> bool:
        return any(
            getattr(self, f.name) is not None
            for f in dataclasses.fields(self)
            if f.name != "allow_below_floor"
        )

    def describe(self) -> str:
        return ", ".join(
            f"{f.name}={getattr(self, f.name):g}"
            for f in dataclasses.fields(self)
            if f.name != "allow_below_floor" and getattr(self, f.name) is not None
        )

    def apply(self, base: ControllerConfig) -> ControllerConfig:
        changes = {
            k: getattr(self, k)
            for k in ("epsilon_pct", "k_min_n_per_m", "alpha", "kp_mm_s_per_pct")
            if getattr(self, k) is not None
        }
        det = {}
        if self.threshold is not None:
            det["threshold"] = self.threshold
        if self.n_persist is not None:
            det["n_persist"] = self.n_persist
        if det:
            changes["detector"] = dataclasses.replace(base.detector, **det)
        if self.k_min_n_per_m is not None and self.k_min_n_per_m > base.k_max_n_per_m:
            changes["k_max_n_per_m"] = self.k_min_n_per_m
        try:
            return dataclasses.replace(base, **changes)
        except ValueError as e:  # a combination the controller config refuses
            raise ValueError(rooted(str(e), ["what_if"])) from None


def check_floor(cfg: ControllerConfig, allow_below_floor: bool) -> str | None:
    """Build the what-if controller as the robot builds its own (gripper/gate.py): below the
    certified floor that raises the robot's FloorError (a ValueError, its message naming the
    floor and the speeds that would reach it), unless allow_below_floor; then the robot's
    warning is returned instead. None: at or above the floor."""
    from lerobot_dsgrasp.gripper.gate import build_controller

    checked = dataclasses.replace(cfg, allow_below_floor=allow_below_floor)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            build_controller(checked, checked.method)
        except ValueError as e:
            raise ValueError(
                rooted(str(e), ["what_if"]) + " (the robot would refuse this controller; "
                "--what_if.allow_below_floor=true replays it anyway)"
            ) from None
    floor = [str(w.message) for w in caught if "floor" in str(w.message)]
    return floor[0] if floor else None


@dataclass
class WhatIf:
    episode: int
    grasp: int
    outcome: str  # see classify()
    contact_tick: int | None
    commit_tick: int | None
    stop_gap_mm: float | None  # recorded gap at the what-if commit tick
    r_hat_at_stop_pct: float | None  # the what-if estimate at its commit tick
    recorded_commit_tick: int | None
    recorded_stop_gap_mm: float | None
    r_hat_at_recorded_stop_pct: float | None  # the what-if estimate at the recorded stop
    epsilon_pct: float

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class WhatIfTrace:
    r_hat: np.ndarray
    phase: np.ndarray
    command: np.ndarray  # m/s the what-if controller would have commanded


def replay_controller(cfg: ControllerConfig, gap_mm: np.ndarray, effort: np.ndarray):
    """Feed recorded samples to a fresh controller; returns its per-tick trace and state."""
    with warnings.catch_warnings():
        # A what-if below the floor is a legitimate question; the floor is reported apart.
        warnings.simplefilter("ignore")
        ctrl = dataclasses.replace(cfg, allow_below_floor=True).build()
    n = len(gap_mm)
    r_hat, phase, command = np.zeros(n), np.zeros(n, dtype=int), np.zeros(n)
    for i in range(n):
        g = float(gap_mm[i]) * 1e-3
        command[i] = ctrl.step(g, float(effort[i]))
        r_hat[i] = ctrl.state.r_hat
        phase[i] = int(ctrl.state.phase)
    return WhatIfTrace(r_hat, phase, command), ctrl.state


def what_if(
    trace: EpisodeTrace, audit: GraspAudit, cfg: ControllerConfig
) -> tuple[WhatIf, WhatIfTrace | None]:
    """Where `cfg` would have stopped on the recorded samples of one audited grasp."""
    if audit.grasp < 0:
        return (
            WhatIf(
                audit.episode,
                audit.grasp,
                "no grasp",
                None,
                None,
                None,
                None,
                None,
                None,
                None,
                cfg.epsilon_pct,
            ),
            None,
        )
    n = audit.n_ticks
    gap = trace.state[tm.GAP_MM][audit.start_frame : audit.start_frame + n]
    wt, state = _replay_grasp(trace, audit, cfg)
    rec_commit = audit.commit_tick
    # The recorded close ended at its commit (after which the jaw held) or, without one, at
    # the grasp's end: samples past it show a held jaw, not a closing one.
    rec_end = rec_commit if rec_commit is not None else n - 1
    commit = state.commit_tick
    contact = state.latch_tick
    outcome = classify(contact, commit, rec_commit, rec_end)
    return (
        WhatIf(
            episode=audit.episode,
            grasp=audit.grasp,
            outcome=outcome,
            contact_tick=contact,
            commit_tick=commit,
            stop_gap_mm=float(gap[commit]) if commit is not None else None,
            r_hat_at_stop_pct=float(wt.r_hat[commit]) * 100 if commit is not None else None,
            recorded_commit_tick=rec_commit,
            recorded_stop_gap_mm=float(gap[rec_commit]) if rec_commit is not None else None,
            r_hat_at_recorded_stop_pct=float(wt.r_hat[rec_end]) * 100 if n else None,
            epsilon_pct=cfg.epsilon_pct,
        ),
        wt,
    )


def classify(contact: int | None, commit: int | None, rec_commit: int | None, rec_end: int) -> str:
    """How the what-if stop relates to the recorded one."""
    if contact is None:
        return "no contact detected (threshold never held)"
    if commit is None:
        return "still closing when the recording ends: a later stop, how much later unknown"
    if rec_commit is None:
        if commit <= rec_end:
            return "stops (the recording never committed)"
        return "stops after the recorded close ended: open-loop, unreliable"
    if commit < rec_commit:
        return "stops earlier"
    if commit == rec_commit:
        return "stops at the same tick"
    # After the recorded commit the jaw held, so the what-if saw a held jaw, not its own close.
    return "stops later: beyond the recorded close, open-loop, unreliable"


@dataclass
class RecordedSettings:
    """What the recording itself says about the controller that made it."""

    config: ControllerConfig  # the base of every what-if
    notes: list[str]
    contact_reproduced: int  # grasps whose latch tick the replay of `config` reproduces
    commit_reproduced: int
    n_grasps: int


def _fraction_median(num: np.ndarray, den: np.ndarray) -> float | None:
    ok = np.isfinite(num) & np.isfinite(den) & (np.abs(den) > 1e-9)
    return float(np.median(num[ok] / den[ok])) if ok.any() else None


def infer_recorded_settings(
    traces: dict[int, EpisodeTrace], audits: list[GraspAudit], recorded: ControllerConfig
) -> RecordedSettings:
    """`recorded` with epsilon, alpha and D (given k_min) read off the telemetry, and the
    contact threshold checked by replaying every grasp.

    r_hat = F_hat / (k_min D) and F_hat = (I - I0) / alpha make alpha and the product k_min D
    exact functions of the recorded columns; only their split needs `recorded.k_min_n_per_m`.
    The threshold is not recorded: if `recorded.detector.threshold` does not reproduce the
    recorded latch ticks, the largest threshold consistent with every latch is used instead.
    """
    notes: list[str] = []
    grasps = [a for a in audits if a.grasp >= 0 and a.contact_tick is not None]
    eps, alpha, kd = [], [], []
    for a in grasps:
        st = traces[a.episode].state
        sl = slice(a.start_frame + a.contact_tick, a.start_frame + a.n_ticks)
        f = st[tm.FORCE_HAT][sl]
        pos = f > 0
        eps.append(float(np.median(st[tm.EPSILON][sl])))
        al = _fraction_median(st[tm.EFFORT][sl][pos] - a.baseline_effort, f[pos])
        if al is not None and al > 0:
            alpha.append(al)
        if a.k_min_d is not None:
            kd.append(a.k_min_d)
    cfg = recorded
    changes = {}
    if eps:  # a default only: each grasp is replayed at its own recorded epsilon
        changes["epsilon_pct"] = float(np.median(eps)) * 100
    if alpha:
        changes["alpha"] = float(np.median(alpha))
    if kd:
        changes["diameter_mm"] = float(np.median(kd)) / recorded.k_min_n_per_m * 1e3
    if kd and max(kd) > 1.01 * min(kd):
        lo, hi = (v / recorded.k_min_n_per_m * 1e3 for v in (min(kd), max(kd)))
        notes.append(
            f"D differs between grasps ({lo:.3g}-{hi:.3g} mm given k_min="
            f"{recorded.k_min_n_per_m:g}); each grasp is replayed with its own D"
        )
    for name, value in changes.items():
        given = getattr(recorded, name)
        if name == "epsilon_pct" or (name == "diameter_mm" and len(set(kd)) > 1):
            continue
        if isinstance(given, float) and abs(value - given) > 0.01 * abs(given):
            what = "D (from k_min D)" if name == "diameter_mm" else name
            notes.append(f"{what} read off the recording: {value:.4g} (configured {given:.4g})")
    cfg = dataclasses.replace(cfg, **changes, allow_below_floor=True)

    def reproduce(c: ControllerConfig) -> tuple[int, int]:
        n_contact = n_commit = 0
        for a in grasps:
            _, state = _replay_grasp(traces[a.episode], a, at_recorded_epsilon(c, a))
            n_contact += state.latch_tick == a.contact_tick
            n_commit += state.commit_tick == a.commit_tick
        return n_contact, n_commit

    n_contact, n_commit = reproduce(cfg)
    if grasps and n_contact < len(grasps):
        bounds = []
        for a in grasps:
            st = traces[a.episode].state
            hi = a.start_frame + a.contact_tick + 1
            lo = hi - cfg.detector.n_persist
            bounds.append(float(np.min(st[tm.EFFORT][lo:hi])) - a.baseline_effort)
        candidate = dataclasses.replace(
            cfg, detector=dataclasses.replace(cfg.detector, threshold=min(bounds))
        )
        c_contact, c_commit = reproduce(candidate)
        if c_contact > n_contact:
            notes.append(
                f"detector.threshold={cfg.detector.threshold:.4g} reproduced {n_contact} of "
                f"{len(grasps)} recorded contact latches; using {min(bounds):.4g}, the largest "
                f"threshold consistent with the recording ({c_contact} reproduced)"
            )
            cfg, n_contact, n_commit = candidate, c_contact, c_commit
    return RecordedSettings(cfg, notes, n_contact, n_commit, len(grasps))


def at_recorded_epsilon(cfg: ControllerConfig, audit: GraspAudit) -> ControllerConfig:
    """cfg at the epsilon and k_min D the grasp was recorded with (D = k_min D / k_min)."""
    changes = {}
    if np.isfinite(audit.epsilon_pct):
        changes["epsilon_pct"] = float(audit.epsilon_pct)
    if audit.k_min_d is not None and cfg.diameter_mm != "auto":
        changes["diameter_mm"] = audit.k_min_d / cfg.k_min_n_per_m * 1e3
    return dataclasses.replace(cfg, **changes)


def _replay_grasp(trace: EpisodeTrace, audit: GraspAudit, cfg: ControllerConfig):
    s, n = audit.start_frame, audit.n_ticks
    return replay_controller(
        cfg, trace.state[tm.GAP_MM][s : s + n], trace.state[tm.EFFORT][s : s + n]
    )
