"""`dsgrasp-audit`: what a recorded dataset's gripper did, grasp by grasp.

    dsgrasp-audit --root=~/.cache/huggingface/lerobot/me/grasps
    dsgrasp-audit --root=DATA --fail_on_violation=true            # exit 1 if a bound broke
    dsgrasp-audit --root=DATA --what_if.epsilon_pct=1.0 --what_if.k_min_n_per_m=4000
    dsgrasp-audit --root=DATA --replay.enabled=true --replay.k_n_per_m=2500 --replay.diameter_mm=40
    dsgrasp-audit --root=DATA --telemetry_dir=~/my_sidecars   # the robot's telemetry_dir

The controller telemetry comes from the robot's telemetry sidecar (searched under the
robots' default root, $HF_LEROBOT_HOME/dsgrasp_telemetry, or --telemetry_dir), aligned to each
episode by its exact (observation.state, action) frames; datasets that hold the telemetry in
observation.state (telemetry_in_state=true, older recordings) are read from there.
The dataset is read offline and never written to; the report (JSON, one PNG per episode)
goes to --output_dir (default ./dsgrasp_audit/<dataset folder>). Exit codes: 0 fine,
1 a violation with --fail_on_violation, 2 bad input (missing channel, root or file).
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from lerobot_dsgrasp.audit.episode import AuditSettings
from lerobot_dsgrasp.audit.replay import ReplayConfig
from lerobot_dsgrasp.control import EPSILON_MAX, ControllerConfig
from lerobot_dsgrasp.control.detector_config import MAX_EFFORT, MAX_SPEED_MM_S, MAX_STIFFNESS
from lerobot_dsgrasp.control.validation import (
    check_finite,
    check_types,
    require_in_range,
    require_int_in_range,
    require_optional,
)


@dataclass
class WhatIfConfig:
    """Overrides of the recorded controller settings; unset (None) keeps the recorded value."""

    epsilon_pct: float | None = None
    k_min_n_per_m: float | None = None
    alpha: float | None = None
    threshold: float | None = None  # detector.threshold, effort units
    n_persist: int | None = None
    kp_mm_s_per_pct: float | None = None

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
        return any(getattr(self, f.name) is not None for f in dataclasses.fields(self))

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
        return dataclasses.replace(base, **changes)


@dataclass
class AuditConfig:
    root: str = ""  # the dataset folder (the one holding meta/ and data/)
    repo_id: str | None = None  # only names the dataset; default local/<folder name>
    # Where the robot wrote its telemetry sidecar (its telemetry_dir): a root of sessions or
    # one session folder. None: the robots' default root ($HF_LEROBOT_HOME/dsgrasp_telemetry).
    telemetry_dir: str | None = None
    episodes: list[int] | None = None  # default: all
    output_dir: str | None = None  # default ./dsgrasp_audit/<folder name>
    plots: bool = True
    fail_on_violation: bool = False
    # The controller settings the dataset was recorded with (the robot's `control:` section).
    # epsilon, alpha and D are read off the telemetry anyway; k_min splits k_min*D, and the
    # threshold is checked against the recorded latches. Base of every what-if.
    recorded: ControllerConfig = field(default_factory=ControllerConfig)
    what_if: WhatIfConfig = field(default_factory=WhatIfConfig)
    settings: AuditSettings = field(default_factory=AuditSettings)
    replay: ReplayConfig = field(default_factory=ReplayConfig)

    def __post_init__(self) -> None:
        check_types(self, AuditConfig)
        for e in self.episodes or ():
            if e < 0:
                raise ValueError(f"episodes={self.episodes!r} is invalid: expected indices >= 0")

    def resolved_output_dir(self) -> Path:
        if self.output_dir:
            return Path(self.output_dir).expanduser()
        name = Path(self.root).expanduser().resolve().name or "dataset"
        return Path("dsgrasp_audit") / name


def parse_args(argv: Sequence[str] | None = None) -> AuditConfig:
    import draccus
    from draccus.utils import ParsingError

    from lerobot_dsgrasp.cli.parsing import config_error_message

    args = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg = draccus.parse(AuditConfig, args=args, prog="dsgrasp-audit")
    except ParsingError as err:
        raise ValueError(config_error_message(err)) from err
    if not cfg.root:
        raise ValueError("--root is required: the local dataset folder (holding meta/ and data/)")
    return cfg


def main(argv: Sequence[str] | None = None) -> int:
    from lerobot_dsgrasp.audit.dataset import DatasetError

    try:
        cfg = parse_args(argv)
    except ValueError as err:
        print(f"dsgrasp-audit: error: {err}", file=sys.stderr)
        return 2
    try:
        if cfg.replay.enabled:
            from lerobot_dsgrasp.audit.replay import run_replay_audit

            return run_replay_audit(cfg)
        return run_audit(cfg)
    except DatasetError as err:
        print(f"dsgrasp-audit: error: {err}", file=sys.stderr)
        return 2


def run_audit(cfg: AuditConfig) -> int:
    from tqdm import tqdm

    from lerobot_dsgrasp.audit.dataset import DatasetError, load_dataset
    from lerobot_dsgrasp.audit.episode import audit_episode
    from lerobot_dsgrasp.audit.report import (
        audit_table,
        plot_episode,
        summary,
        whatif_table,
        write_json,
    )
    from lerobot_dsgrasp.audit.telemetry import attach_telemetry
    from lerobot_dsgrasp.audit.whatif import (
        at_recorded_epsilon,
        infer_recorded_settings,
        what_if,
    )

    info, traces = load_dataset(cfg.root, cfg.repo_id, cfg.episodes)
    traces, source = attach_telemetry(info, traces, cfg.telemetry_dir)
    out = cfg.resolved_output_dir()
    if out.resolve().is_relative_to(info.root):
        raise DatasetError(
            f"output_dir={str(out)!r} is inside the dataset; the audit never "
            "writes into a dataset, choose another folder"
        )
    audits = []
    by_episode = {}
    for trace in tqdm(traces, desc="audit", unit="ep", disable=len(traces) < 5):
        grasps = audit_episode(trace, cfg.settings)
        by_episode[trace.episode_index] = grasps
        audits.extend(grasps)
    print(
        f"{info.root} ({info.robot_type}, {info.fps:g} fps): "
        f"{len(traces)} episodes, {sum(a.grasp >= 0 for a in audits)} grasps; "
        f"{source.describe()}"
    )
    for note in source.notes:
        print(f"note: {note}")
    print(audit_table(audits))

    whatifs, wtraces, wcfg = None, {}, None
    if cfg.what_if.enabled:
        traces_by_ep = {t.episode_index: t for t in traces}
        rec = infer_recorded_settings(traces_by_ep, audits, cfg.recorded)
        for note in rec.notes:
            print(f"note: {note}")
        print(
            f"replaying the recorded settings reproduces {rec.contact_reproduced}/"
            f"{rec.n_grasps} contact ticks and {rec.commit_reproduced}/{rec.n_grasps} "
            "commit ticks"
        )
        if rec.n_grasps and rec.commit_reproduced < rec.n_grasps:
            print(
                f"note: commit ticks differ where the recording's controller was not "
                f"--recorded.method={cfg.recorded.method} (or its kp / v_close differ)"
            )
        wcfg = cfg.what_if.apply(rec.config)
        whatifs = []
        for a in audits:
            gcfg = cfg.what_if.apply(at_recorded_epsilon(rec.config, a))
            w, wt = what_if(traces_by_ep[a.episode], a, gcfg)
            whatifs.append(w)
            if wt is not None:
                wtraces.setdefault(a.episode, {})[a.grasp] = wt
        print(f"\nwhat if ({_describe_whatif(cfg.what_if)}):")
        print(whatif_table(whatifs))

    write_json(
        out / "audit.json",
        info,
        audits,
        dataclasses.asdict(cfg.settings),
        whatifs,
        dataclasses.asdict(wcfg) if wcfg is not None else None,
    )
    if cfg.plots:
        for trace in tqdm(traces, desc="plots", unit="ep", disable=len(traces) < 5):
            plot_episode(
                out / f"episode_{trace.episode_index:04d}.png",
                trace,
                by_episode[trace.episode_index],
                wtraces.get(trace.episode_index),
                wcfg.epsilon_pct if wcfg is not None else None,
            )
    s = summary(audits)
    print(
        f"\n{s['grasps']} grasps: bound broken in {s['bound_broken']}, "
        f"{s['timeouts']} timeouts"
        + (
            f", {s['damaged']} damaged, true strain above epsilon in {s['true_above_epsilon']}"
            if "damaged" in s
            else ""
        )
        + f"; report in {out}/audit.json"
    )
    if cfg.fail_on_violation and s["violations"]:
        print(f"dsgrasp-audit: {s['violations']} grasp(s) violated the bound", file=sys.stderr)
        return 1
    return 0


def _describe_whatif(w: WhatIfConfig) -> str:
    return ", ".join(
        f"{f.name}={getattr(w, f.name):g}"
        for f in dataclasses.fields(w)
        if getattr(w, f.name) is not None
    )


if __name__ == "__main__":
    sys.exit(main())
