"""`dsgrasp-audit`: what a recorded dataset's gripper did, grasp by grasp.

    dsgrasp-audit --root=~/.cache/huggingface/lerobot/me/grasps
    dsgrasp-audit --root=DATA --fail_on_violation=true            # exit 1 if a grasp broke
    dsgrasp-audit --root=DATA --what_if.epsilon_pct=1.6 --what_if.k_min_n_per_m=4000
    dsgrasp-audit --root=DATA --replay.enabled=true --replay.k_n_per_m=4000 --replay.diameter_mm=40
    dsgrasp-audit --root=DATA --telemetry_dir=~/my_sidecars   # the robot's telemetry_dir
    dsgrasp-audit --session=~/.cache/huggingface/lerobot/dsgrasp_telemetry/<session>  # no dataset

The controller telemetry comes from the robot's telemetry sidecar (searched under the
robots' default root, $HF_LEROBOT_HOME/dsgrasp_telemetry, or --telemetry_dir), aligned to each
episode by its exact (observation.state, action) frames: lerobot-record's and lerobot-rollout's
datasets alike; datasets that hold the telemetry in observation.state (telemetry_in_state=true,
older recordings) are read from there. --session audits sidecar sessions that have no dataset
(lerobot-eval with --env.telemetry_sidecar=true, lerobot-teleoperate) through the same checks.
The dataset is read offline and never written to; the report (JSON, one PNG per episode)
goes to --output_dir (default outputs/dsgrasp_audit/<dataset folder>).

Every grasp's verdict is held, broken, external load or (an episode without one) no grasp, by
one rule (lerobot_dsgrasp/audit/checks.py); a violation is a broken grasp. Exit codes:
    0    audited (with --fail_on_violation: and no grasp broke the bound)
    1    --fail_on_violation=true and at least one grasp is broken
    3    --fail_on_violation=true, no grasp broken, and at least one external load (on
         hardware: a hold whose r_hat stayed above epsilon by the noise margin, a load from
         outside the jaw the bound does not cover)
    2    bad input or a crash: a config value out of range, a what-if below the certified
         floor, no such dataset, a missing channel or sidecar, a corrupt file, an internal
         error; the last line on stderr says what ("dsgrasp-audit: error: ...")
    130  interrupted (Ctrl-C)
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from lerobot_dsgrasp.audit.episode import AuditSettings
from lerobot_dsgrasp.audit.replay import ReplayConfig
from lerobot_dsgrasp.audit.whatif import WhatIfConfig
from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.control.validation import check_types, require_int_in_range

EXIT_OK, EXIT_VIOLATION, EXIT_ERROR, EXIT_INTERRUPTED = 0, 1, 2, 130
EXIT_EXTERNAL_LOAD = 3
PROG = "dsgrasp-audit"

__all__ = ["AuditConfig", "WhatIfConfig", "main", "parse_args", "run_audit"]


@dataclass
class AuditConfig:
    """dsgrasp-audit: one verdict per grasp, held / broken / external load / no grasp (a
    violation is a broken grasp; docs/lerobot.md, "The audit"). Exit codes: 0 audited (with
    --fail_on_violation: no grasp broken); 1 --fail_on_violation and a broken grasp; 2 bad input
    or a crash, the last line on stderr saying what; 3 --fail_on_violation, none broken, an
    external load; 130 interrupted."""

    root: str = ""  # the dataset folder (the one holding meta/ and data/)
    # Audit telemetry sidecar sessions instead of a dataset: one session folder or a root of
    # them (lerobot-eval with --env.telemetry_sidecar=true, lerobot-teleoperate, scripts).
    session: str | None = None
    repo_id: str | None = None  # only names the dataset; default local/<folder name>
    # Where the robot wrote its telemetry sidecar (its telemetry_dir): a root of sessions or
    # one session folder. None: the robots' default root ($HF_LEROBOT_HOME/dsgrasp_telemetry).
    telemetry_dir: str | None = None
    episodes: list[int] | None = None  # default: all
    output_dir: str | None = None  # default outputs/dsgrasp_audit/<folder name>
    plots: bool = True
    fail_on_violation: bool = False
    # The jaw mapping where the recording has none (no sidecar manifest): -1 when closing
    # lowers gripper.pos (a stock SO-101 calibration), 1 when it raises it. A recorded mapping
    # always wins; one that contradicts this is refused.
    close_dir: float | None = None
    # The controller settings the dataset was recorded with (the robot's `control:` section),
    # for recordings whose sidecar manifest does not carry them; the manifest's are used
    # otherwise. Base of every what-if.
    recorded: ControllerConfig = field(default_factory=ControllerConfig)
    what_if: WhatIfConfig = field(default_factory=WhatIfConfig)
    settings: AuditSettings = field(default_factory=AuditSettings)
    replay: ReplayConfig = field(default_factory=ReplayConfig)

    def __post_init__(self) -> None:
        check_types(self, AuditConfig)
        if self.close_dir is not None and (
            isinstance(self.close_dir, bool) or self.close_dir not in (-1, 1)
        ):
            raise ValueError(
                f"close_dir={self.close_dir!r} is invalid: expected -1 (closing lowers "
                "gripper.pos, a stock SO-101) or 1 (closing raises it)"
            )
        for name in ("plots", "fail_on_violation"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(
                    f"{name}={getattr(self, name)!r} is invalid: expected true or false"
                )
        for e in self.episodes or []:
            require_int_in_range("episodes", e, 0, 10**9)
        if self.root and self.session:
            raise ValueError(
                f"session={self.session!r} is invalid with root={self.root!r}: expected one of "
                "them (--root audits a dataset, --session sidecar sessions without one)"
            )
        if self.session and self.replay.enabled:
            raise ValueError(
                f"session={self.session!r} is invalid with replay.enabled=true: expected --root "
                "(the replay audit needs a dataset's actions)"
            )

    def resolved_output_dir(self) -> Path:
        if self.output_dir:
            return Path(self.output_dir).expanduser()
        where = self.root or self.session or "."
        name = Path(where).expanduser().resolve().name or "dataset"
        return Path("outputs") / "dsgrasp_audit" / name


def parse_args(argv: Sequence[str] | None = None) -> AuditConfig:
    from lerobot_dsgrasp.cli.parsing import parse_config

    cfg = parse_config(AuditConfig, argv, PROG)
    if not cfg.root and not cfg.session:
        raise ValueError(
            "--root is required: the local dataset folder (holding meta/ and data/); or "
            "--session=<sidecar session folder> to audit a robot's sessions without a dataset"
        )
    return cfg


def error(message: str) -> int:
    """The last line a user reads: what is wrong, on stderr; exit code 2."""
    print(f"{PROG}: error: {' '.join(str(message).split())}", file=sys.stderr)
    return EXIT_ERROR


def main(argv: Sequence[str] | None = None) -> int:
    try:
        cfg = parse_args(argv)
        if cfg.replay.enabled:
            from lerobot_dsgrasp.audit.replay import run_replay_audit

            return run_replay_audit(cfg)
        return run_audit(cfg)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except ValueError as err:  # bad input: DatasetError, a config check, the floor
        return error(str(err))
    except Exception as err:  # a crash: never exit 1, which means a violation
        import traceback

        traceback.print_exc()
        return error(f"internal error ({type(err).__name__}: {err}); please report it")


def _load(cfg: AuditConfig):
    from lerobot_dsgrasp.audit.dataset import load_dataset
    from lerobot_dsgrasp.audit.telemetry import attach_telemetry

    if cfg.session:
        from lerobot_dsgrasp.audit.sessions import load_sessions, loop_rates

        info, traces, found = load_sessions(cfg.session)
        if cfg.episodes is not None:
            traces = [t for t in traces if t.episode_index in cfg.episodes]
        described = f"{len(found)} sidecar session(s): " + ", ".join(
            f"{i} = {p.name}" for i, p in enumerate(found)
        )
        if loop_rates(traces):
            described += f"; {loop_rates(traces)}, frames at the control rate"
        return info, traces, described, []
    info, traces = load_dataset(cfg.root, cfg.repo_id, cfg.episodes)
    traces, source = attach_telemetry(info, traces, cfg.telemetry_dir)
    return info, traces, source.describe(), source.notes


def run_audit(cfg: AuditConfig) -> int:
    from tqdm import tqdm

    from lerobot_dsgrasp.audit.dataset import DatasetError
    from lerobot_dsgrasp.audit.episode import audit_dataset
    from lerobot_dsgrasp.audit.recorded import FROM_MANIFEST
    from lerobot_dsgrasp.audit.report import (
        audit_table,
        findings,
        plot_episode,
        summary,
        summary_line,
        write_json,
    )

    info, traces, described, source_notes = _load(cfg)
    out = cfg.resolved_output_dir()
    if out.resolve().is_relative_to(info.root):
        raise DatasetError(
            f"output_dir={str(out)!r} is inside the dataset; the audit never "
            "writes into a dataset, choose another folder"
        )
    by_episode = audit_dataset(traces, cfg.settings, info.robot_type, cfg.close_dir)
    audits = [a for t in traces for a in by_episode[t.episode_index]]
    kind = "session(s)" if cfg.session else "episode(s)"
    print(
        f"{info.root} ({info.robot_type or 'robot types differ'}, {info.fps:g} fps): "
        f"{len(traces)} {kind}, {sum(a.grasp >= 0 for a in audits)} grasps; {described}"
    )
    for note in source_notes:
        print(f"note: {note}")
    for source in sorted({a.close_dir_source for a in audits} - {FROM_MANIFEST}):
        eps = sorted({a.episode for a in audits if a.close_dir_source == source})
        print(f"note: close direction of episode(s) {_ranges(eps)}: {source}")
    for warning in sorted({n for a in audits for n in a.notes if "guarantee" in n}):
        print(f"warning: {warning}")
    print(audit_table(audits, cfg.settings.damage_ticks))
    for line in findings(audits):
        print(line)

    whatifs, wtraces, wcfg = None, {}, None
    if cfg.what_if.enabled:
        whatifs, wtraces, wcfg = _run_whatif(cfg, traces, audits)

    titles = {}
    if cfg.plots:
        for trace in tqdm(traces, desc="plots", unit="ep", disable=len(traces) < 5):
            ep = trace.episode_index
            titles[f"episode_{ep:04d}.png"] = plot_episode(
                out / f"episode_{ep:04d}.png",
                trace,
                by_episode[ep],
                wtraces.get(ep),
                wcfg.epsilon_pct if wcfg is not None else None,
            )
    write_json(
        out / "audit.json",
        info,
        audits,
        dataclasses.asdict(cfg.settings),
        whatifs,
        dataclasses.asdict(wcfg) if wcfg is not None else None,
        titles,
    )
    s = summary(audits)
    print(f"\n{summary_line(s)}; report in {out}/audit.json")
    if cfg.fail_on_violation and s["violations"]:
        print(f"{PROG}: {s['violations']} grasp(s) broke the bound (violations)", file=sys.stderr)
        return EXIT_VIOLATION
    if cfg.fail_on_violation and s["external_load"]:
        print(
            f"{PROG}: {s['external_load']} grasp(s) held under an external load (the bound "
            "covers the gripper's own squeeze, not the arm's)",
            file=sys.stderr,
        )
        return EXIT_EXTERNAL_LOAD
    return EXIT_OK


def _run_whatif(cfg: AuditConfig, traces, audits):
    """Each grasp replayed under the what-if settings, from the recorded ones (the sidecar
    manifest's, else --recorded read against the telemetry), floor-checked as the robot would."""
    from lerobot_dsgrasp.audit.recorded import recorded_robot
    from lerobot_dsgrasp.audit.report import whatif_table
    from lerobot_dsgrasp.audit.whatif import (
        at_recorded_epsilon,
        check_floor,
        infer_recorded_settings,
        what_if,
    )

    traces_by_ep = {t.episode_index: t for t in traces}
    grasps = [a for a in audits if a.grasp >= 0]
    given = cfg.recorded != ControllerConfig()
    robots = {ep: recorded_robot(t) for ep, t in traces_by_ep.items()}
    bases, rec = {}, None
    if given or any(robots[a.episode].control is None for a in grasps):
        rec = infer_recorded_settings(traces_by_ep, audits, cfg.recorded)
        for note in rec.notes:
            print(f"note: {note}")
    for a in grasps:
        manifest = robots[a.episode].control
        base = manifest if manifest is not None and not given else rec.config
        bases[(a.episode, a.grasp)] = at_recorded_epsilon(base, a)
    from_manifest = sum(robots[a.episode].control is not None and not given for a in grasps)
    print(
        f"recorded settings: {from_manifest} of {len(grasps)} grasp(s) from the robot's "
        "sidecar manifest" + ("" if from_manifest == len(grasps) else ", the rest --recorded")
    )
    contact = commit = n = 0
    warned: list[str] = []
    for a in grasps:
        if a.contact_tick is None:
            continue
        w, _ = what_if(traces_by_ep[a.episode], a, bases[(a.episode, a.grasp)])
        n += 1
        contact += w.contact_tick == a.contact_tick
        commit += w.commit_tick == a.commit_tick
    print(
        f"replaying the recorded settings reproduces {contact}/{n} contact ticks and "
        f"{commit}/{n} commit ticks"
    )
    whatifs, wtraces, wcfg = [], {}, None
    for a in audits:
        base = bases.get((a.episode, a.grasp), cfg.recorded)
        gcfg = cfg.what_if.apply(base)
        if a.grasp >= 0:
            message = check_floor(gcfg, cfg.what_if.allow_below_floor)
            if message and message not in warned:
                warned.append(message)
                print(f"warning: what_if (allow_below_floor): {message}")
        wcfg = wcfg or gcfg
        w, wt = what_if(traces_by_ep[a.episode], a, gcfg)
        whatifs.append(w)
        if wt is not None:
            wtraces.setdefault(a.episode, {})[a.grasp] = wt
    print(f"\nwhat if ({cfg.what_if.describe()}):")
    print(whatif_table(whatifs))
    return whatifs, wtraces, wcfg


def _ranges(values: list[int]) -> str:
    return ", ".join(str(v) for v in values[:10]) + (" ..." if len(values) > 10 else "")


if __name__ == "__main__":
    sys.exit(main())
