"""Replay audit: a dataset's recorded gripper commands replayed onto so101_dsgrasp_sim.

Any SO-101 dataset (also a plain so101_follower one, without effort telemetry: a policy's or
a teleoperator's demonstrations) has an `action` column with `gripper.pos`. Each episode is
replayed twice onto the simulated arm holding a chosen object (k, D): once with the
controller off (the gripper goes where the recording told it) and once with the
epsilon-bounded controller on, and the simulation's ground truth says what strain each run
caused and whether the paper's damage rule (r_hook > 1.5 % for >= 5 ticks) fired.

What is replayed: the gripper channel, resampled to the simulation's 50 Hz by holding each
recorded action until the next (zero-order hold). The arm stays at the simulation's grasp
pose unless `replay_arm` is set, because a real arm's calibrated joint zeros are not the
model's (its joint goals would move the simulated gripper elsewhere). Recorded gripper units
map to the simulated ones as `gripper_offset + gripper_scale * recorded`; the default
identity assumes the recording's 0-100 spans the same jaw travel as the model's.

The defaults are the case the certificate is stated for: the softest object it covers
(k = k_min = 2000 N/m) and a certified epsilon below the damage onset (1.4 %: above the
default controller's certified floor at every paper size, 1.39 % at 35 mm, and below the
1.5 % damage line). The "on" run breaks the bound, the audit's simulation rule, when its true
strain stays above epsilon for damage_ticks ticks; that is what --fail_on_violation fails on.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field

import numpy as np

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.control.validation import (
    check_types,
    require_choice,
    require_in_range,
    require_int_in_range,
)
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.sim.metrics import DAMAGE_STRAIN, DAMAGE_TICKS, is_damaged, longest_run_above

from .dataset import DatasetError, EpisodeTrace

GRIPPER_POS = "gripper.pos"
SIM_FPS = 50.0
# Certified at every paper size with the default controller (floor 1.39 % at 35 mm) and below
# the 1.5 % damage line: the replay's default bound.
REPLAY_EPSILON_PCT = 1.4
# The object sizes so101_dsgrasp_sim accepts (object_diameter_mm).
SIM_DIAMETERS_MM = (30.0, 50.0)


def _replay_control() -> ControllerConfig:
    return ControllerConfig(epsilon_pct=REPLAY_EPSILON_PCT)


@dataclass
class ReplayConfig:
    enabled: bool = False
    # The object's stiffness: by default k_min, the softest object the guarantee covers (a
    # ripe tomato is soft).
    k_n_per_m: float = 2000.0
    diameter_mm: float = 40.0
    controller: str = "strain"  # the "on" run (strain | fixed_low | fixed_high)
    # The "on" run's controller settings (the simulation preset, amperes); k_min should be
    # the softest object the task grasps. Default: the default controller at a certified
    # epsilon below the damage line (REPLAY_EPSILON_PCT).
    control: ControllerConfig = field(default_factory=_replay_control)
    effort_preset: str = "paper"
    seed: int = 0
    replay_arm: bool = False
    gripper_scale: float = 1.0
    gripper_offset: float = 0.0
    damage_strain_pct: float = DAMAGE_STRAIN * 100
    damage_ticks: int = DAMAGE_TICKS

    def __post_init__(self) -> None:
        check_types(self, ReplayConfig, "replay.")
        for name in ("enabled", "replay_arm"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(
                    f"replay.{name}={getattr(self, name)!r} is invalid: expected true or false"
                )
        require_in_range("replay.k_n_per_m", self.k_n_per_m, 0.0, 1e6, "N/m")
        lo, hi = SIM_DIAMETERS_MM
        require_in_range("replay.diameter_mm", self.diameter_mm, lo, hi, "mm", False)
        require_choice("replay.controller", self.controller, ("strain", "fixed_low", "fixed_high"))
        require_choice("replay.effort_preset", self.effort_preset, ("paper", "feetech"))
        require_int_in_range("replay.seed", self.seed, 0, 2**31 - 1)
        require_in_range("replay.gripper_scale", self.gripper_scale, 0.0, 100.0)
        require_in_range(
            "replay.gripper_offset", self.gripper_offset, -100.0, 100.0, "gripper units", False
        )
        require_in_range("replay.damage_strain_pct", self.damage_strain_pct, 0.0, 100.0, "%")
        require_int_in_range("replay.damage_ticks", self.damage_ticks, 1, 10_000)
        self._check_floor()

    def _check_floor(self) -> None:
        """The "on" controller at the replayed D, checked as the robot checks its own: an
        epsilon below the certified floor is refused now, not at the first episode."""
        from lerobot_dsgrasp.gripper.gate import build_controller

        control = dataclasses.replace(self.control, diameter_mm=self.diameter_mm)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # allow_below_floor: the robot warns, we run
            try:
                build_controller(control, self.controller)
            except ValueError as e:
                raise ValueError(f"replay.control.{e}") from None

    def guarantee_warnings(self) -> list[str]:
        """What the replay's setup means for the guarantee (printed before the table)."""
        out = []
        k, k_min = self.k_n_per_m, self.control.k_min_n_per_m
        if k < k_min:
            out.append(
                f"replay.k_n_per_m={k:g} is below replay.control.k_min_n_per_m={k_min:g}: the "
                "guarantee (true strain <= epsilon for k >= k_min) does not cover this object"
            )
        if self.control.epsilon_pct >= self.damage_strain_pct:
            out.append(
                f"replay.control.epsilon_pct={self.control.epsilon_pct:g} is at or above the "
                f"damage line ({self.damage_strain_pct:g} %): a bound held there can still damage"
            )
        return out

    def robot_config(self, controller: str, episode: int):
        from lerobot_dsgrasp.robots import SO101DsgraspSimConfig

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "off" builds a shadow estimator below any floor
            return SO101DsgraspSimConfig(
                id="replay",
                controller=controller,
                telemetry_sidecar=False,
                control=dataclasses.replace(self.control, method="strain"),
                object_k_n_per_m=self.k_n_per_m,
                object_diameter_mm=self.diameter_mm,
                effort_preset=self.effort_preset,
                seed=self.seed + episode,
            )


@dataclass
class RunOutcome:
    peak_pct: float  # max true strain
    sustained_pct: float  # the largest strain held for >= damage_ticks consecutive ticks
    damage: bool
    ticks_above_damage_line: int
    above_epsilon_ticks: int  # the longest run of ticks above the "on" run's epsilon
    bound_broken: bool  # above epsilon for >= damage_ticks ticks (the audit's sim rule)
    n_grasps: int  # grasps the gripper gate started (each gets a fresh cube)
    true_strain: np.ndarray = field(repr=False)


@dataclass
class ReplayResult:
    episode: int
    n_frames: int
    n_ticks: int
    off: RunOutcome
    on: RunOutcome

    def as_dict(self) -> dict:
        def run(r: RunOutcome) -> dict:
            d = dataclasses.asdict(r)
            d.pop("true_strain")
            return d

        return {
            "episode": self.episode,
            "n_frames": self.n_frames,
            "n_ticks": self.n_ticks,
            "controller_off": run(self.off),
            "controller_on": run(self.on),
        }


def sustained(strain: np.ndarray, ticks: int) -> float:
    """max over windows of `ticks` consecutive samples of their minimum."""
    s = np.asarray(strain, dtype=float)
    if s.size < ticks:
        return float("nan")
    windows = np.lib.stride_tricks.sliding_window_view(s, ticks)
    return float(windows.min(axis=1).max())


def resample(n_frames: int, fps: float) -> np.ndarray:
    """Recorded frame index for each 50 Hz simulation tick (zero-order hold)."""
    n_ticks = max(1, int(round(n_frames * SIM_FPS / fps)))
    return np.minimum((np.arange(n_ticks) * fps / SIM_FPS).astype(int), n_frames - 1)


def replay_episode(trace: EpisodeTrace, cfg: ReplayConfig, controller: str) -> RunOutcome:
    from lerobot_dsgrasp.robots import SO101DsgraspSim

    if GRIPPER_POS not in trace.action:
        raise DatasetError(
            f"episode {trace.episode_index}: the action column has no {GRIPPER_POS!r} "
            f"(found {', '.join(trace.action) or 'nothing'}); the replay needs SO-101 actions"
        )
    robot = SO101DsgraspSim(cfg.robot_config(controller, trace.episode_index))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot.connect()
    try:
        index = resample(len(trace), trace.fps)
        gripper = cfg.gripper_offset + cfg.gripper_scale * trace.action[GRIPPER_POS]
        gripper = np.clip(gripper, 0.0, 100.0)
        arm_keys = [f"{m}.pos" for m in tm.MOTORS[:-1]] if cfg.replay_arm else []
        true = np.empty(len(index))
        for t, i in enumerate(index):
            robot.get_observation()
            true[t] = robot.telemetry[tm.TRUE_STRAIN]  # ground truth is never an observation
            action = {GRIPPER_POS: float(gripper[i])}
            for k in arm_keys:
                if k in trace.action:
                    action[k] = float(trace.action[k][i])
            robot.send_action(action)
        n_grasps = robot.gate.n_grasps
    finally:
        robot.disconnect()
    line = cfg.damage_strain_pct / 100
    above = longest_run_above(true, cfg.control.epsilon)
    return RunOutcome(
        peak_pct=float(true.max()) * 100,
        sustained_pct=sustained(true, cfg.damage_ticks) * 100,
        damage=is_damaged(true, line, cfg.damage_ticks),
        ticks_above_damage_line=int(np.count_nonzero(true > line)),
        above_epsilon_ticks=int(above),
        bound_broken=above >= cfg.damage_ticks,
        n_grasps=int(n_grasps),
        true_strain=true,
    )


def replay_dataset(traces: list[EpisodeTrace], cfg: ReplayConfig, progress=None):
    results = []
    for trace in traces:
        off = replay_episode(trace, cfg, "off")
        on = replay_episode(trace, cfg, cfg.controller)
        results.append(ReplayResult(trace.episode_index, len(trace), len(off.true_strain), off, on))
        if progress is not None:
            progress()
    return results


def replay_table(results: list[ReplayResult]) -> str:
    """Per episode: the recorded frames, the 50 Hz simulation ticks they became, and per run
    the peak strain, the strain held for damage_ticks ticks, the bound and damage verdicts
    (ticks count simulation ticks, as the PNG's x axis does)."""
    head = (
        "ep",
        "frames",
        "ticks",
        "off peak%",
        "off held%",
        "off damage",
        "on peak%",
        "on held%",
        "on >eps",
        "on damage",
        "grasps",
    )
    rows = [
        (
            str(r.episode),
            str(r.n_frames),
            str(r.n_ticks),
            f"{r.off.peak_pct:.2f}",
            f"{r.off.sustained_pct:.2f}",
            "yes" if r.off.damage else "no",
            f"{r.on.peak_pct:.2f}",
            f"{r.on.sustained_pct:.2f}",
            "BROKEN" if r.on.bound_broken else "held",
            "yes" if r.on.damage else "no",
            str(r.on.n_grasps),
        )
        for r in results
    ]
    widths = [
        max(len(h), *(len(row[i]) for row in rows)) if rows else len(h) for i, h in enumerate(head)
    ]
    lines = [
        "  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True)),
        "  ".join("-" * w for w in widths),
    ]
    lines += ["  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)) for row in rows]
    return "\n".join(lines)


def plot_replay(path, result: ReplayResult, cfg: ReplayConfig) -> str:
    """One episode's PNG, both runs' true strain (drawn by report.plot_replay); its title."""
    from .report import plot_replay as draw

    return draw(path, result, cfg, SIM_FPS)


def run_replay_audit(cfg) -> int:
    """`dsgrasp-audit --replay.enabled=true`: cfg is the CLI's AuditConfig."""
    import json
    import sys

    from tqdm import tqdm

    from .dataset import load_dataset

    info, traces = load_dataset(cfg.root, cfg.repo_id, cfg.episodes)
    if GRIPPER_POS not in info.action_names:
        raise DatasetError(
            f"{info.root}: the action feature has no {GRIPPER_POS!r} (found "
            f"{', '.join(info.action_names) or 'no action feature'}); the replay needs an "
            "SO-101 dataset's actions"
        )
    out = cfg.resolved_output_dir()
    if out.resolve().is_relative_to(info.root):
        raise DatasetError(f"output_dir={str(out)!r} is inside the dataset; choose another")
    rc = cfg.replay
    for warning in rc.guarantee_warnings():
        print(f"warning: {warning}")
    with tqdm(total=len(traces), desc="replay", unit="ep") as bar:
        results = replay_dataset(traces, rc, progress=lambda: bar.update(1))
    print(
        f"{info.root} ({info.robot_type}, {info.fps:g} fps) replayed onto so101_dsgrasp_sim "
        f"with k={rc.k_n_per_m:g} N/m, D={rc.diameter_mm:g} mm; on = {rc.controller} at "
        f"epsilon {rc.control.epsilon_pct:g} %, k_min {rc.control.k_min_n_per_m:g} N/m"
    )
    print(replay_table(results))
    if str(info.robot_type).startswith("so101_dsgrasp"):
        print(
            f"note: recorded on {info.robot_type}, whose controller bounded these requests: "
            "'off' shows what the recorded requests do unbounded, not what the recording did "
            "(dsgrasp-audit without --replay audits that, from the robot's telemetry sidecar)"
        )
    print(
        f"frames = recorded frames, ticks = the {SIM_FPS:g} Hz simulation ticks replayed from "
        f"them; held% = the largest strain held for >= {rc.damage_ticks} ticks (damage when "
        f"above {rc.damage_strain_pct:g} %); on >eps = BROKEN when the controller-on run's "
        f"true strain stayed above epsilon for >= {rc.damage_ticks} ticks (the audit's rule)"
    )
    out.mkdir(parents=True, exist_ok=True)
    report = {
        "dataset": {"root": str(info.root), "robot_type": info.robot_type, "fps": info.fps},
        "replay": dataclasses.asdict(rc),
        "episodes": [r.as_dict() for r in results],
        "summary": {
            "damaged_off": sum(r.off.damage for r in results),
            "damaged_on": sum(r.on.damage for r in results),
            "broken_on": sum(r.on.bound_broken for r in results),
            "episodes": len(results),
        },
    }
    (out / "replay.json").write_text(json.dumps(report, indent=2) + "\n")
    if cfg.plots:
        titles = {}
        for r in results:
            titles[r.episode] = plot_replay(out / f"replay_episode_{r.episode:04d}.png", r, rc)
        report["titles"] = titles
        (out / "replay.json").write_text(json.dumps(report, indent=2) + "\n")
    s = report["summary"]
    print(
        f"\ndamage in {s['damaged_off']}/{s['episodes']} episodes with the requests unbounded, "
        f"{s['damaged_on']}/{s['episodes']} with the controller on; the bound broken in "
        f"{s['broken_on']}/{s['episodes']} with the controller on; report in {out}/replay.json"
    )
    if cfg.fail_on_violation and s["broken_on"]:
        print(
            f"dsgrasp-audit: {s['broken_on']} episode(s) broke the bound even with the "
            "controller on (violations)",
            file=sys.stderr,
        )
        return 1
    return 0
