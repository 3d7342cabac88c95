"""`dsgrasp-certify`: the certified floor of a controller config, and the Monte-Carlo check of
the certificate where it binds (lerobot_dsgrasp/studies/certificate.py).

    dsgrasp-certify                                   # the default controller, quick check
    dsgrasp-certify --study.corner_runs=30000 --study.broad_runs=10000 --study.hold_s=60
    dsgrasp-certify --control.v_close_mm_s=5 --control.detector.noise_sigma=0.004 \\
        --study.corner_runs=0 --study.broad_runs=0      # only the floor, in parts

Any ControllerConfig field is a `--control.*` flag (or a `control:` block in --config_path).
Prints the floor's parts at the smallest declared D, then one line per study, and writes
summary.md, results.json and plots under --study.output_dir (default outputs/certificate/).
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from lerobot_dsgrasp.control import ControllerConfig
from lerobot_dsgrasp.control.validation import (
    check_finite,
    check_types,
    require_in_range,
    require_int_in_range,
)


@dataclass
class StudyConfig:
    corner_runs: int = 2000
    broad_runs: int = 500
    fault_seeds: int = 2  # runs per fault stream and stiffness
    push_runs: int = 500  # broad draws with a push across the table or an obstacle
    hold_s: float = 10.0  # hold after the commit, seconds
    paper_runs: int = 200  # the paper's law on the first corner runs, for comparison
    # corner runs per sensor / servo condition of issue 19 (studies/conditions.py), each
    # applied from the close's first tick on: before the latch as well as in the hold
    condition_runs: int = 0
    workers: int = 0  # 0: one per core (local) or every CPU of the cluster (ray)
    # where the runs go: "local" (a process pool here) or "ray" (docs/scaling.md); ray_address
    # "" starts a local cluster on demand, "auto" or host:port joins one
    executor: str = "local"
    ray_address: str = ""
    output_dir: str = "outputs/certificate"

    def __post_init__(self) -> None:
        check_types(self, StudyConfig, "study.")
        for name in (
            "corner_runs",
            "broad_runs",
            "fault_seeds",
            "push_runs",
            "paper_runs",
            "condition_runs",
        ):
            require_int_in_range(f"study.{name}", getattr(self, name), 0, 10**7)
        require_int_in_range("study.workers", self.workers, 0, 1024)
        require_in_range("study.hold_s", self.hold_s, 0.0, 3600.0, "s")
        if not self.output_dir.strip():
            raise ValueError("study.output_dir='' is invalid: expected a folder for the results")
        check_finite(self, StudyConfig, "study.")
        from lerobot_dsgrasp.studies.executor import check_executor

        check_executor("study.", self.executor, self.ray_address)


@dataclass
class CertifyConfig:
    control: ControllerConfig = field(
        default_factory=lambda: ControllerConfig(diameter_mm="auto", epsilon_pct=3.0)
    )
    study: StudyConfig = field(default_factory=StudyConfig)

    def __post_init__(self) -> None:
        check_types(self, CertifyConfig)


def parse_args(argv: Sequence[str] | None = None) -> CertifyConfig:
    from lerobot_dsgrasp.cli.parsing import parse_config

    return parse_config(CertifyConfig, argv, "dsgrasp-certify")


def main(argv: Sequence[str] | None = None) -> int:
    try:
        try:
            cfg = parse_args(argv)
        except ValueError as e:
            print(f"dsgrasp-certify: {e}", file=sys.stderr)
            return 2
        return run(cfg)
    except KeyboardInterrupt:  # at any point: parsing (draccus imports lerobot) or the runs
        print("dsgrasp-certify: interrupted", file=sys.stderr)
        return 130


def run(cfg: CertifyConfig) -> int:
    with warnings.catch_warnings():
        # below the floor the run is refused, or said uncertified once: every controller
        # the study builds there would warn again
        warnings.filterwarnings("ignore", message=".*running uncertified")
        return _run(cfg)


def _run(cfg: CertifyConfig) -> int:
    import os

    from tqdm import tqdm

    from lerobot_dsgrasp.studies import certificate as cs
    from lerobot_dsgrasp.studies.conditions import ISSUE_CONDITIONS
    from lerobot_dsgrasp.studies.executor import make_executor

    base = cfg.control
    st = cfg.study
    workers = st.workers or (os.cpu_count() or 1 if st.executor == "local" else 0)
    d_min = base.min_diameter_mm
    floor_cfg = dataclasses.replace(base, diameter_mm=d_min, allow_below_floor=True)
    parts = floor_cfg.build().floor_parts()
    if parts is None:
        print(
            "dsgrasp-certify: hold_law='paper' has no certificate (docs/method.md)", file=sys.stderr
        )
        return 2
    uncertified = _below_floor(base)
    if uncertified and not base.allow_below_floor:
        print(f"dsgrasp-certify: error: {uncertified}", file=sys.stderr)
        return 2
    out = Path(st.output_dir)
    for stale in ("results.json", "summary.md", "corner.png"):  # a rerun leaves no old figure
        (out / stale).unlink(missing_ok=True)
    model = base.admitted.describe()
    print(model)
    print(f"at k_min = {base.k_min_n_per_m:g} N/m, D = {d_min:g} mm: {parts.describe()}")
    ran = f"ran at control.epsilon_pct = {base.epsilon_pct:g} %" + (
        f": uncertified (allow_below_floor=true), {uncertified}" if uncertified else ""
    )
    print(ran)
    hold = max(1, round(st.hold_s / base.control_period_s))
    designs = {
        "corner": cs.corner_runs(base, st.corner_runs, hold),
        "broad": cs.broad_runs(base, st.broad_runs, hold),
        "faults": cs.fault_runs(base, st.fault_seeds, min(hold, 500)),
        "push": cs.push_runs(base, st.push_runs, hold),
    }
    for c in ISSUE_CONDITIONS if st.condition_runs else ():
        within = "admitted" if c.admitted_by(base.admitted) else "outside the admitted model"
        designs[f"condition {c.name} ({c.covers}; {within})"] = cs.condition_runs(
            base, st.condition_runs, hold, c
        )
    paper = [dataclasses.replace(r, hold_law="paper") for r in designs["corner"][: st.paper_runs]]
    designs["corner, paper's law"] = paper
    # the paper's close time on the broad draws (its law and 5 mm/s close), for the ratio
    designs["broad, paper's law"] = [
        dataclasses.replace(r, hold_law="paper", hold_ticks=1)
        for r in designs["broad"][: st.paper_runs]
    ]
    total = sum(len(v) for v in designs.values())
    results: dict[str, dict] = {}
    outcomes: dict[str, list] = {}
    started = time.monotonic()
    executor = make_executor(st.executor, workers, ray_address=st.ray_address)
    with executor, tqdm(total=total, unit="run", desc="certify", disable=total == 0) as bar:
        workers = executor.workers
        for name, runs in designs.items():
            outcomes[name] = cs.run_all(base, runs, workers, bar.update, executor)
    bound = {"faults": cs.fault_bound(base)}
    lines = []
    for name, runs in designs.items():
        if not runs:
            continue
        summary = cs.summarize(runs, outcomes[name], bound.get(name, lambda r: r.epsilon))
        results[name] = dataclasses.asdict(summary)
        lines.append(f"{name}: {summary.line()}")
    faults = cs.fault_table(designs["faults"], outcomes["faults"], bound["faults"])
    if designs["broad"] and designs["broad, paper's law"]:
        n = len(designs["broad, paper's law"])
        ratio = (
            cs.summarize(designs["broad"][:n], outcomes["broad"][:n]).mean_close_ticks
            / (results["broad, paper's law"]["mean_close_ticks"])
        )
        results["close_time_ratio"] = ratio
        lines.append(f"close time, budget law over the paper's on the same draws: {ratio:.2f}x")
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(
        json.dumps(
            {
                "floor": parts.as_dict(),
                "epsilon_pct": base.epsilon_pct,
                "uncertified": uncertified or None,
                "admitted": base.admitted.as_dict(),
                "studies": results,
                "faults": faults,
                "control": dataclasses.asdict(base),
                "study": dataclasses.asdict(st),
            },
            indent=2,
            default=str,
        )
        + "\n"
    )
    _write_summary(out / "summary.md", parts, [ran, model, *lines], faults)
    _plot(
        out / "corner.png",
        designs["corner"],
        outcomes["corner"],
        paper,
        outcomes.get("corner, paper's law", []),
    )
    for line in lines:
        print(line)
    print(f"{total} runs in {time.monotonic() - started:.0f} s on {workers} worker(s) -> {out}")
    return 0


def _below_floor(base: ControllerConfig) -> str:
    """Why base's epsilon is below the certified floor of a declared size (one message for
    the whole range, control/validation.py), or ""."""
    from lerobot_dsgrasp.control.validation import below_floor_message

    # the floor table above is at the smallest declared D, whatever diameter_mm says
    sizes = {base.min_diameter_mm, base.max_diameter_mm}
    if base.diameter_m is not None:
        sizes.add(float(base.diameter_mm))
    floors = {}
    for d in sorted(sizes):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sized = dataclasses.replace(base, diameter_mm=d, allow_below_floor=True).build()
        floors[d] = sized.floor * 100.0
    if base.epsilon_pct >= max(floors.values()):
        return ""
    return below_floor_message(
        "control.epsilon_pct", base.epsilon_pct, floors, refusing=not base.allow_below_floor
    )


def _write_summary(path: Path, parts, lines: list[str], faults: list[dict]) -> None:
    text = ["# Certificate check", "", parts.describe(), ""]
    text += [f"- {line}" for line in lines]
    text += [
        "",
        "| fault stream | runs | worst peak - bound (%) | held | aborted |",
        "|---|---|---|---|---|",
    ]
    for f in faults:
        aborted = ", ".join(f"{k} {v}" for k, v in sorted(f["aborted"].items())) or "-"
        text.append(
            f"| {f['fault']} | {f['runs']} | {f['worst_margin_pct']:+.3f} | "
            f"{f['held']} | {aborted} |"
        )
    path.write_text("\n".join(text) + "\n")


def _plot(path: Path, runs, outcomes, paper_runs, paper_outcomes) -> None:
    if not runs:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    eps = runs[0].epsilon * 100
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.hist([o.peak * 100 for o in outcomes], bins=60, alpha=0.7, label="budget law")
    if paper_outcomes:
        ax.hist([o.peak * 100 for o in paper_outcomes], bins=60, alpha=0.6, label="paper's law")
    ax.axvline(eps, color="k", ls="--", label=f"epsilon = floor = {eps:.3f} %")
    ax.set_xlabel("peak true strain after the latch (%)")
    ax.set_ylabel("runs")
    ax.set_title(
        f"binding corner: k = k_min, D = {runs[0].diameter_m * 1e3:g} mm, "
        f"{len(runs)} runs, {runs[0].hold_ticks * 0.02:g} s hold"
    )
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
