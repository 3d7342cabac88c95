"""The holding-load study of docs/results.md ("Holding load", `dsgrasp-holding-load`).

What a hold costs the gripper's servo: the dsgrasp hold (the strain controller, closing onto
the object and holding at epsilon) beside LeRobot's stock `so101_follower` gripper, which a
leader squeezed shut drives to its fully closed goal, where it stalls on the object at its
torque limit. The same objects (each size x stiffness), the same start (jaws 2 mm wider than
the object, which rests against the fixed pad), the same hold after the close.

The servo (sim/drive.py): Menagerie's position actuator, full torque 2.94 N m, capped as
`SOFollower.configure()` caps the gripper, Max_Torque_Limit 500 = 50 % (the dsgrasp robot
keeps LeRobot's registers by default, so both grippers run under the same cap);
Protection_Current 250 (1.63 A) lies above the 1.25 A the cap draws, so the cap binds. The
sensitivity row `stock_full` runs the stock close at full torque (Max_Torque_Limit 1000: a
servo configured without LeRobot's limit; DESIGN.md section 8's 38 N at the pad).
Measured per run: the drive's torque as load units (|Present_Load|, 0.1 % of full torque),
the modelled current tau / kt, the winding's heat I^2 R, the squeeze at the pad and the
object's strain; means over the hold, peaks over the whole run (the close included).

Not modelled: the servo's overload protection (Overload_Torque 25, Protection_Time) and any
temperature; docs/hardware.md says how to measure both on a real arm.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lerobot_dsgrasp.control.validation import require_choice, require_in_range
from lerobot_dsgrasp.robots.so101_dsgrasp.config_so101_dsgrasp import LEROBOT_MAX_TORQUE_LIMIT
from lerobot_dsgrasp.sim import drive
from lerobot_dsgrasp.sim.effort import PRESETS
from lerobot_dsgrasp.sim.trial_config import CONTROL_PERIOD_S, TrialConfig, build_controller

DSGRASP, STOCK, STOCK_FULL = "dsgrasp", "stock", "stock_full"
GRIPPERS = (DSGRASP, STOCK, STOCK_FULL)
WINDING_OHM = 2.72  # the identified STS3215's winding (DESIGN.md section 7)
OPENING_M = 0.002
STOCK_CLOSE_S = 0.5  # the stock goal jumps shut; its jaw has stalled well before this
MAX_CLOSE_TICKS = 2000


@dataclass
class HoldingLoadConfig:
    output_dir: str = "outputs/holding_load"
    # The objects: every size x stiffness (mm, N/m), as the paper's cubes.
    diameters_mm: list[float] = field(default_factory=lambda: [35.0, 40.0, 45.0])
    stiffnesses_n_per_m: list[float] = field(default_factory=lambda: [2000.0, 4000.0, 10000.0])
    hold_s: float = 10.0  # the hold after the close, the same for every gripper
    epsilon_pct: float = 1.5  # the dsgrasp hold's strain bound
    effort_preset: str = "paper"  # the effort signal the dsgrasp controller reads
    grippers: list[str] = field(default_factory=lambda: list(GRIPPERS))
    seed: int = 0  # the effort noise of the dsgrasp runs
    quick: bool = False  # two objects (40 mm at 2000 and 10000 N/m), 2 s hold: the tests' form
    progress: bool = True
    # Summarise recorded telemetry sessions instead of simulating (a real arm's
    # --robot.telemetry_dir; docs/hardware.md, "Holding load on a real arm"): the hold is where
    # the gripper request is at or below closed_below, from settle_s after it first is.
    sessions: str | None = None
    closed_below: float = 5.0
    settle_s: float = 2.0

    def __post_init__(self) -> None:
        for name in ("diameters_mm", "stiffnesses_n_per_m", "grippers"):
            if not getattr(self, name):
                raise ValueError(
                    f"HoldingLoadConfig.{name}=[] is invalid; accepted: a non-empty list"
                )
        for d in self.diameters_mm:
            require_in_range("diameters_mm", d, 30.0, 50.0, "mm, the scene's cube range", False)
        for k in self.stiffnesses_n_per_m:
            require_in_range("stiffnesses_n_per_m", k, 500.0, 1e5, "N/m", False)
        for g in self.grippers:
            require_choice("grippers", g, GRIPPERS)
        require_in_range("hold_s", self.hold_s, 0.1, 600.0, "s", False)
        require_in_range("epsilon_pct", self.epsilon_pct, 0.1, 10.0, "%", False)
        require_choice("effort_preset", self.effort_preset, tuple(PRESETS))
        require_in_range("closed_below", self.closed_below, 0.0, 100.0, "gripper units", False)
        require_in_range("settle_s", self.settle_s, 0.0, 3600.0, "s", False)

    def objects(self) -> list[tuple[float, float]]:
        if self.quick:
            return [(40.0, 2000.0), (40.0, 10000.0)]
        return [(d, k) for d in self.diameters_mm for k in self.stiffnesses_n_per_m]

    @property
    def hold_ticks(self) -> int:
        return round((2.0 if self.quick else self.hold_s) / CONTROL_PERIOD_S)


@dataclass
class HoldRun:
    """One gripper on one object: per-tick series over the whole run, the hold's start."""

    gripper: str
    diameter_mm: float
    k_n_per_m: float
    t_s: np.ndarray
    torque_nm: np.ndarray
    force_n: np.ndarray
    strain: np.ndarray
    hold_start: int
    full_torque_nm: float
    committed: bool = True

    @property
    def load(self) -> np.ndarray:
        return drive.LOAD_FULL_SCALE * np.abs(self.torque_nm) / self.full_torque_nm

    @property
    def current_a(self) -> np.ndarray:
        return np.abs(self.torque_nm) / drive.KT_NM_PER_A

    def summary(self) -> dict:
        h = slice(self.hold_start, None)
        current = self.current_a
        return dict(
            gripper=self.gripper,
            diameter_mm=self.diameter_mm,
            k_n_per_m=self.k_n_per_m,
            load_mean=float(self.load[h].mean()),
            load_peak=float(self.load.max()),
            current_mean_a=float(current[h].mean()),
            current_peak_a=float(current.max()),
            heat_mean_w=float((current[h] ** 2).mean() * WINDING_OHM),
            force_mean_n=float(self.force_n[h].mean()),
            force_peak_n=float(self.force_n.max()),
            strain_hold_pct=100.0 * float(self.strain[h].mean()),
            strain_peak_pct=100.0 * float(self.strain.max()),
            committed=self.committed,
        )


def run_hold(cfg: HoldingLoadConfig, gripper: str, diameter_mm: float, k: float) -> HoldRun:
    """Close `gripper` on the object and hold it for cfg.hold_ticks (arm still, on the table)."""
    from lerobot_dsgrasp.sim.scene_config import ObjectParams
    from lerobot_dsgrasp.sim.trial import get_scene

    scene = get_scene()
    scene.reset(
        ObjectParams(k_n_per_m=k, diameter_m=diameter_mm * 1e-3),
        seed=[int(cfg.seed), 1],
        effort_preset=cfg.effort_preset,
        opening_m=OPENING_M,
    )
    act = drive.gripper_actuator(scene)
    full = drive.full_torque_nm(scene, act)
    limit = 1000 if gripper == STOCK_FULL else LEROBOT_MAX_TORQUE_LIMIT
    torque, force, strain = [], [], []

    def step() -> None:
        scene.step()
        torque.append(drive.drive_torque_nm(scene, act))
        force.append(scene.force_n)
        strain.append(scene.true_strain)

    committed = True
    with drive.torque_limit(scene, limit):
        if gripper == DSGRASP:
            trial = TrialConfig(
                method="strain",
                epsilon_pct=cfg.epsilon_pct,
                k_n_per_m=k,
                diameter_mm=diameter_mm,
                effort_preset=cfg.effort_preset,
            )
            ctrl = build_controller(trial, diameter_mm)
            ctrl.reset()
            state = ctrl.state

            def tick() -> None:
                scene.close_gripper(ctrl.step(scene.gap_m, scene.effort))
                step()

            while not (state.committed or state.timed_out or state.aborted):
                if len(torque) >= MAX_CLOSE_TICKS:
                    break
                tick()
            committed = bool(state.committed)
        else:
            # the leader's gripper squeezed shut: the goal at the closed end of the range
            scene.set_gripper_goal(scene.model.jnt_range[scene.model.joint("gripper").id][0])

            def tick() -> None:
                step()

            for _ in range(round(STOCK_CLOSE_S / CONTROL_PERIOD_S)):
                tick()
        hold_start = len(torque)
        for _ in range(cfg.hold_ticks):
            tick()
    n = len(torque)
    return HoldRun(
        gripper,
        diameter_mm,
        k,
        np.arange(n) * CONTROL_PERIOD_S,
        np.asarray(torque),
        np.asarray(force),
        np.asarray(strain),
        hold_start,
        full,
        committed,
    )


def run_all(cfg: HoldingLoadConfig) -> list[HoldRun]:
    from tqdm import tqdm

    jobs = [(g, d, k) for d, k in cfg.objects() for g in cfg.grippers]
    runs = []
    for g, d, k in tqdm(jobs, desc="holding load", unit="run", disable=not cfg.progress):
        runs.append(run_hold(cfg, g, d, k))
    return runs


LABELS = {
    DSGRASP: "dsgrasp hold",
    STOCK: "stock so101_follower (Max_Torque_Limit 500)",
    STOCK_FULL: "stock at full torque (sensitivity: Max_Torque_Limit 1000)",
}


def markdown(cfg: HoldingLoadConfig, runs: list[HoldRun]) -> str:
    hold = cfg.hold_ticks * CONTROL_PERIOD_S
    lines = [
        "# Holding load: the dsgrasp hold beside the stock gripper driven closed",
        "",
        f"Hold {hold:g} s after the close; epsilon {cfg.epsilon_pct:g} %; effort preset "
        f"{cfg.effort_preset}; load in 0.1 % of full torque (|Present_Load|), current "
        f"tau / {drive.KT_NM_PER_A} N m/A, heat I^2 x {WINDING_OHM} ohm; means over the hold, "
        "peaks over the run.",
        "",
        "| D (mm) | k (N/m) | gripper | load mean / peak | current mean / peak (A) | "
        "heat (W) | pad force mean / peak (N) | strain hold / peak (%) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in (run.summary() for run in runs):
        mark = "" if r["committed"] else " (no commit)"
        lines.append(
            f"| {r['diameter_mm']:g} | {r['k_n_per_m']:g} | {r['gripper']}{mark} | "
            f"{r['load_mean']:.0f} / {r['load_peak']:.0f} | "
            f"{r['current_mean_a']:.3f} / {r['current_peak_a']:.3f} | {r['heat_mean_w']:.3f} | "
            f"{r['force_mean_n']:.2f} / {r['force_peak_n']:.2f} | "
            f"{r['strain_hold_pct']:.2f} / {r['strain_peak_pct']:.2f} |"
        )
    lines += ["", "Summary (hold means over all objects):", ""]
    lines += [f"- {line}" for line in summary_lines(runs)]
    return "\n".join(lines) + "\n"


def summary_lines(runs: list[HoldRun]) -> list[str]:
    by = {}
    for run in runs:
        by.setdefault(run.gripper, []).append(run.summary())
    out = []
    for g, rows in by.items():
        load = [r["load_mean"] for r in rows]
        out.append(
            f"{LABELS[g]}: load {min(load):.0f}-{max(load):.0f} units, current "
            f"{min(r['current_mean_a'] for r in rows):.3f}-"
            f"{max(r['current_mean_a'] for r in rows):.3f} A, strain peak up to "
            f"{max(r['strain_peak_pct'] for r in rows):.1f} %"
        )
    if DSGRASP in by and STOCK in by:
        ratio = [
            s["load_mean"] / d["load_mean"] for d, s in zip(by[DSGRASP], by[STOCK], strict=True)
        ]
        out.append(
            f"the stalled stock gripper holds with {min(ratio):.0f}-{max(ratio):.0f} x the "
            "dsgrasp hold's load on the same object"
        )
    return out


def figure(runs: list[HoldRun], path: Path, epsilon_pct: float) -> Path:
    """Load over time on the softest 40 mm object; mean holding load and peak strain per
    object, both on log scales (the grippers differ by more than a decade)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_t, ax_l, ax_s) = plt.subplots(1, 3, figsize=(15, 4.4))
    soft = min(runs, key=lambda r: (r.k_n_per_m, abs(r.diameter_mm - 40.0)))
    colors = {DSGRASP: "tab:green", STOCK: "tab:red", STOCK_FULL: "tab:gray"}
    for run in runs:
        if (run.diameter_mm, run.k_n_per_m) == (soft.diameter_mm, soft.k_n_per_m):
            load = np.maximum(run.load, 1.0)  # a log axis
            ax_t.plot(run.t_s, load, color=colors[run.gripper], label=LABELS[run.gripper])
    ax_t.axhline(LEROBOT_MAX_TORQUE_LIMIT, color="k", ls=":", lw=1)
    ax_t.set_yscale("log")
    ax_t.set_ylim(5.0, 3000.0)
    ax_t.set_xlabel("time from the first closing tick (s)")
    ax_t.set_ylabel("gripper load (0.1 % of full torque)")
    ax_t.set_title(
        f"D = {soft.diameter_mm:g} mm, k = {soft.k_n_per_m:g} N/m "
        f"(dotted: Max_Torque_Limit {LEROBOT_MAX_TORQUE_LIMIT})",
        fontsize=9,
    )
    ax_t.legend(fontsize=7, loc="center right")
    objects = sorted({(r.diameter_mm, r.k_n_per_m) for r in runs})
    grippers = [g for g in GRIPPERS if any(r.gripper == g for r in runs)]
    width = 0.8 / len(grippers)
    x = np.arange(len(objects))
    for j, g in enumerate(grippers):
        mine = {(r.diameter_mm, r.k_n_per_m): r.summary() for r in runs if r.gripper == g}
        for ax, key in ((ax_l, "load_mean"), (ax_s, "strain_peak_pct")):
            ax.bar(x + j * width, [mine[o][key] for o in objects], width, color=colors[g], label=g)
    ax_s.axhline(epsilon_pct, color="k", ls=":", lw=1)
    for ax, label in (
        (ax_l, "mean holding load (log)"),
        (ax_s, f"peak strain, % (log; dotted: epsilon {epsilon_pct:g})"),
    ):
        ax.set_yscale("log")
        ax.set_xticks(x + 0.4 - width / 2)
        ax.set_xticklabels([f"{d:g} mm\n{k:g}" for d, k in objects], fontsize=7)
        ax.set_ylabel(label)
        ax.set_xlabel("object: D, k (N/m)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run(cfg: HoldingLoadConfig) -> tuple[Path, Path, list[HoldRun]]:
    """Run every gripper on every object; write holding_load.md and holding_load.png."""
    runs = run_all(cfg)
    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = out / "holding_load.md"
    table.write_text(markdown(cfg, runs))
    png = figure(runs, out / "holding_load.png", cfg.epsilon_pct)
    return table, png, runs
