"""`dsgrasp-demo` (`make demo`): record simulated grasps through lerobot-record, then audit them.

Two short recordings of the simulated SO-101 (so101_dsgrasp_sim) driven by the scripted
grasp teleoperator, each episode one grasp-and-lift of a fresh 4000 N/m cube whose side is
drawn from 35 / 40 / 45 mm: first with the epsilon-bounded strain controller (epsilon 1.5 %),
then with the firm fixed-force baseline on the same cubes. The datasets hold what a policy
sees (observation.state = the six joint positions); the robot writes its controller telemetry
and the simulation's ground truth to its telemetry sidecar. Everything runs offline
(HF_HUB_OFFLINE=1) and is written under ./outputs/demo/<time>/ (datasets and sidecars); the
summary per episode comes from the dataset and its sidecar, aligned frame by frame, through the
same audit `dsgrasp-audit` runs.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from tqdm import tqdm

EPISODE_S = 6.0  # the scripted teleop's 3.4 s script and an idle tail: one grasp per episode
RUNS = (
    # (name, controller, episodes)
    ("strain", "strain", 3),
    ("fixed_high", "fixed_high", 2),
)


def record_command(
    root: Path, controller: str, episodes: int, seed: int, telemetry_dir: Path
) -> list[str]:
    exe = Path(sys.executable).parent / "lerobot-record"
    return [
        str(exe),
        "--robot.type=so101_dsgrasp_sim",
        "--robot.id=dsgrasp_demo",
        f"--robot.controller={controller}",
        f"--robot.telemetry_dir={telemetry_dir}",
        "--robot.object_k_n_per_m=4000",
        "--robot.object_diameter_mm=null",
        f"--robot.seed={seed}",
        "--robot.control.epsilon_pct=1.5",
        "--teleop.type=dsgrasp_scripted",
        "--dataset.repo_id=local/dsgrasp_demo",
        f"--dataset.root={root}",
        "--dataset.single_task=grasp the cube and lift it",
        f"--dataset.num_episodes={episodes}",
        f"--dataset.episode_time_s={EPISODE_S}",
        "--dataset.reset_time_s=0",
        "--dataset.fps=50",
        "--dataset.video=false",
        "--dataset.push_to_hub=false",
        "--play_sounds=false",
    ]


def run_recording(cmd: list[str], bar: tqdm, log_path: Path) -> None:
    """Run lerobot-record, advancing the bar as episodes finish; its log goes to log_path."""
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    started = 0
    with open(log_path, "w") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.PIPE, text=True, env=env)
        for line in proc.stderr:
            log.write(line)
            if re.search(r"Recording episode \d+", line):
                if started:
                    bar.update(1)
                started += 1
        code = proc.wait()
    if code != 0:
        raise SystemExit(f"lerobot-record failed (exit {code}); its log is {log_path}")
    bar.update(1)


def summarize(root: Path, name: str, telemetry_dir: Path) -> tuple[list[list[str]], list]:
    """The demo's rows for one dataset, and its audits: the same audit_dataset and the same
    verdicts (held / broken / no grasp) dsgrasp-audit prints, tabulates and plots."""
    from lerobot_dsgrasp.audit.dataset import load_dataset
    from lerobot_dsgrasp.audit.episode import audit_dataset
    from lerobot_dsgrasp.audit.report import verdict_cell
    from lerobot_dsgrasp.audit.telemetry import attach_telemetry
    from lerobot_dsgrasp.gripper import telemetry as tm

    info, traces = load_dataset(root)
    traces, _ = attach_telemetry(info, traces, telemetry_dir)
    by_episode = audit_dataset(traces, robot_type=info.robot_type)
    rows, audits = [], []
    for trace in traces:
        for a in by_episode[trace.episode_index]:
            audits.append(a)
            contact = a.contact_tick
            gap = trace.state[tm.GAP_MM][a.start_frame + contact] if contact is not None else None
            rows.append(
                [
                    name,
                    str(a.episode),
                    f"{gap:.1f}" if gap is not None else "-",
                    str(contact) if contact is not None else "-",
                    _pct(a.settled_r_hat_pct),
                    _pct(a.true_settled_pct),
                    _pct(a.true_peak_pct),
                    f"{a.epsilon_pct:.2f}",
                    verdict_cell(a),
                    "-" if a.damage is None else ("yes" if a.damage else "no"),
                ]
            )
    return rows, audits


def _pct(value: float | None) -> str:
    return "-" if value is None or value != value else f"{value:.2f}"


def print_table(rows: list[list[str]]) -> None:
    head = [
        "controller",
        "ep",
        "gap@contact mm",
        "contact tick",
        "r^ at stop %",
        "true strain at stop %",
        "true peak %",
        "eps %",
        "verdict",
        "damage",
    ]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    print("  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True)))
    for r in rows:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))


def audit_runs(out: Path, names: list[str]) -> tuple[list[list[str]], list[str], dict]:
    """The demo's table rows, one summary line per run and the audits per run, for the
    datasets out/<name> and their sidecars out/telemetry."""
    from lerobot_dsgrasp.audit.report import summary, summary_line

    rows, lines, audits = [], [], {}
    for name in names:
        r, audits[name] = summarize(out / name, name, out / "telemetry")
        rows += r
        lines.append(f"{name}: {summary_line(summary(audits[name]))}")
    return rows, lines, audits


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="dsgrasp-demo", description=__doc__.split("\n")[0])
    parser.add_argument("--output", default="outputs/demo", help="parent folder of the run")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    out = Path(args.output) / time.strftime("%Y%m%d_%H%M%S")
    out.mkdir(parents=True, exist_ok=False)
    t0 = time.perf_counter()
    commands = []
    with tqdm(total=sum(n for *_, n in RUNS), desc="recording episodes", unit="ep") as bar:
        for name, controller, episodes in RUNS:
            cmd = record_command(out / name, controller, episodes, args.seed, out / "telemetry")
            commands.append(cmd)
            run_recording(cmd, bar, out / f"{name}_record.log")
    from lerobot_dsgrasp.audit.checks import VERDICT_LEGEND

    rows, lines, _ = audit_runs(out, [name for name, *_ in RUNS])
    print()
    print("Simulated SO-101, one grasp-and-lift of a fresh k = 4000 N/m cube per episode")
    print("(D drawn from 35/40/45 mm; 'at stop' = median over the settle window after the")
    print("close commits, paper 4.3):")
    print_table(rows)
    print()
    for line in lines:
        print(line)
    print(textwrap.fill(VERDICT_LEGEND.format(ticks=5) + " (dsgrasp-audit's verdict).", 92))
    print("The fixed-force baseline does not read epsilon at all. r^ may sit above epsilon at")
    print("stop when detecting the contact already cost more (the detection floor, paper 6.3);")
    print("the controller then holds within the strain budget it granted at the latch.")
    print(f"datasets under {out}/ ({time.perf_counter() - t0:.0f} s); recorded with:")
    for cmd in commands:
        print("  " + shlex.join(cmd))
    audit = Path(sys.executable).parent / "dsgrasp-audit"  # as the records: runs as printed
    again = [str(audit), f"--root={out / 'strain'}", f"--telemetry_dir={out / 'telemetry'}"]
    print(f"audit again with: {shlex.join(again)}")


if __name__ == "__main__":
    main()
