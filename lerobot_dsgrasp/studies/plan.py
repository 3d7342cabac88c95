"""`dsgrasp-plan`: safe settings for a user's declared ranges, from the robustness design.

"My produce is 1500-3000 N/m and 30-50 mm, my servo's noise sigma is 4 load units: which
epsilon and closing speed are safe?" `plan(PlanConfig)` runs the robustness preset
(configs/sweep/robustness.yaml) restricted to those ranges (on any executor; its results folder
resumes), reads the safe region off the certified strata (studies/report/robustness.py) and
recommends the fastest closing speed with a safe cell, at the gentlest safe epsilon there,
then writes them as a robot config YAML (`robot.control` of so101_dsgrasp).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lerobot_dsgrasp.sim.effort import get_preset

from .design import PROBE_EPSILON_PCT
from .report.files import write_text
from .report.robustness import by_stratum, safe_region, safe_region_lines
from .runner import SweepOutcome, run_sweep

SIM_DIAMETER_MM = (30.0, 50.0)  # what the simulated jaw pads accept (sim/trial_config.py)


@dataclass
class PlanConfig:
    name: str = "plan"
    k_min_n_per_m: float = 2000.0
    k_max_n_per_m: float = 10000.0
    diameter_mm: list[float] = field(default_factory=lambda: [35.0, 45.0])
    # the sensor's noise sigma in its own units; None = the effort preset's
    sigma: float | None = None
    effort_preset: str = "feetech"
    v_close_mm_s: list[float] = field(default_factory=lambda: [2.0, 6.0])
    epsilon_max_pct: float = 3.0
    # the objects' family: cube | bar (D x 1.6 D x D) | mixed (either, half each)
    object_shape: str = "mixed"
    # the strain at which the user's objects are damaged (> epsilon is then never safe)
    damage_strain_pct: float = 2.5
    min_success: float = 0.95
    n_trials: int = 200
    seed: int = 0
    executor: str = "local"
    ray_address: str = ""
    workers: int = 0
    output_dir: str | None = None  # None: outputs/plan/<name>
    robot_type: str = "so101_dsgrasp"

    def resolved_output_dir(self) -> Path:
        return Path(self.output_dir) if self.output_dir else Path("outputs") / "plan" / self.name


def _bad(name: str, value: Any, accepted: str) -> ValueError:
    return ValueError(f"PlanConfig.{name}={value!r} is invalid; accepted: {accepted}")


def validate_plan(p: PlanConfig) -> None:
    d = p.diameter_mm
    lo, hi = SIM_DIAMETER_MM
    if not (isinstance(d, list | tuple) and len(d) == 2 and lo <= d[0] <= d[1] <= hi):
        raise _bad("diameter_mm", d, f"[low, high] within the simulated pads' [{lo:g}, {hi:g}] mm")
    if not (0 < p.k_min_n_per_m <= p.k_max_n_per_m and math.isfinite(p.k_max_n_per_m)):
        raise _bad("k_max_n_per_m", p.k_max_n_per_m, "a stiffness >= k_min_n_per_m > 0")
    if p.sigma is not None and not (isinstance(p.sigma, int | float) and p.sigma > 0):
        raise _bad("sigma", p.sigma, "None (the preset's) or a noise sigma > 0 in effort units")
    if not 0 < p.min_success <= 1:
        raise _bad("min_success", p.min_success, "a fraction in (0, 1]")
    if not 0 < p.damage_strain_pct <= 10:
        raise _bad("damage_strain_pct", p.damage_strain_pct, "a strain in (0, 10] %")


def sweep_args(p: PlanConfig) -> list[str]:
    """The robustness preset's command line for these ranges (also printed for reruns)."""
    preset = get_preset(p.effort_preset)
    scale = 1.0 if p.sigma is None else p.sigma / preset.sigma
    return [
        "--preset=robustness",
        f"--name={p.name}",
        f"--output_dir={p.resolved_output_dir() / 'sweep'}",
        f"--design.n_trials={p.n_trials}",
        f"--design.seed={p.seed}",
        "--design.miscalibration_share=0.0",
        f"--design.diameter_mm=[{p.diameter_mm[0]}, {p.diameter_mm[1]}]",
        f"--design.v_close_mm_s=[{p.v_close_mm_s[0]}, {p.v_close_mm_s[1]}]",
        f"--design.noise_scale=[{scale:.6g}, {scale:.6g}]",
        f"--design.epsilon_max_pct={p.epsilon_max_pct}",
        f"--design.object_shape={p.object_shape}",
        f"--trial.effort_preset={p.effort_preset}",
        f"--trial.k_min_n_per_m={p.k_min_n_per_m}",
        f"--trial.k_max_n_per_m={p.k_max_n_per_m}",
        f"--trial.damage_strain_pct={p.damage_strain_pct}",
        f"--executor={p.executor}",
        f"--ray_address={p.ray_address}",
        f"--workers={p.workers}",
    ]


@dataclass
class Plan:
    outcome: SweepOutcome
    region: list[dict[str, Any]]
    recommended: dict[str, Any] | None
    yaml_path: Path | None
    # with nothing recommended: the slowest speed and its certified floor (%), to say why
    slowest_floor: tuple[float, float] | None = None
    damage_strain_pct: float = math.inf


def recommend(
    region: list[dict[str, Any]], floor_pct, damage_pct: float = math.inf
) -> dict[str, Any] | None:
    """The fastest closing speed with a safe cell above the certified floor at the smallest D
    for that speed (floor_pct(v)) and below the damage strain (the certificate bounds the
    strain by epsilon, so an epsilon above damage_pct does not keep the object whole), and
    its gentlest such cell: the cell's middle epsilon, or the floor where that lies inside the
    cell, never above damage_pct."""
    floors: dict[float, float] = {}
    for v in sorted({c["v_close_mm_s"] for c in region}, reverse=True):
        floors[v] = floor = math.ceil(floor_pct(v) * 1000.0) / 1000.0
        if floor > damage_pct:
            continue  # no epsilon is both certified and below the damage strain here
        cells = [c for c in region if c["v_close_mm_s"] == v and c["safe"]]
        cells = [
            c for c in cells if c["epsilon_pct"][1] > floor and c["epsilon_pct"][0] < damage_pct
        ]
        if cells:
            cell = min(cells, key=lambda c: c["epsilon_pct"][0])
            e0, e1 = cell["epsilon_pct"]
            eps = min(max(0.5 * (e0 + e1), floor), damage_pct)
            return {**cell, "epsilon_pct_recommended": round(eps, 3), "floor_pct": floor}
    return None


def floor_at_smallest_d(cfg, p: PlanConfig):
    """v -> the certified floor (%) at the smallest D: the larger of the simulated
    controller's and, for the real robot, that of its hardware defaults (its jaw map's slope
    error and goal grid add to it) with the user's sigma and priors."""
    import dataclasses

    from lerobot_dsgrasp.gripper.config import hardware_control_defaults
    from lerobot_dsgrasp.sim.trial_config import build_controller

    d_mm = p.diameter_mm[0]

    def floor(v: float) -> float:
        vp = min(v, cfg.trial.v_persist_mm_s or v)
        t = dataclasses.replace(
            cfg.trial,
            diameter_mm=d_mm,
            v_close_mm_s=v,
            v_persist_mm_s=vp,
            noise_scale=cfg.design.noise_scale[1],
            epsilon_pct=PROBE_EPSILON_PCT,  # the floor does not depend on it (design._Floors)
        )
        sim = build_controller(t, d_mm).floor
        if p.robot_type != "so101_dsgrasp":
            return 100.0 * sim
        hw = hardware_control_defaults()
        hw = dataclasses.replace(
            hw,
            diameter_mm=d_mm,
            k_min_n_per_m=p.k_min_n_per_m,
            k_max_n_per_m=p.k_max_n_per_m,
            v_close_mm_s=v,
            v_persist_mm_s=vp,
            epsilon_pct=PROBE_EPSILON_PCT,
            detector=dataclasses.replace(
                hw.detector, noise_sigma=p.sigma or hw.detector.noise_sigma
            ),
        )
        return 100.0 * max(sim, hw.build().floor)

    return floor


def plan(p: PlanConfig, parse_sweep_args) -> Plan:
    """Run (or resume) the restricted design and recommend; parse_sweep_args: argv ->
    SweepConfig (the CLI's parser, so the preset is found as dsgrasp-sweep finds it)."""
    validate_plan(p)
    cfg = parse_sweep_args(sweep_args(p))
    cfg.show_progress = True
    outcome = run_sweep(cfg)
    region = safe_region(outcome.rows, p.min_success) if not outcome.interrupted else []
    floor_pct = floor_at_smallest_d(cfg, p)
    rec = recommend(region, floor_pct, p.damage_strain_pct)
    path = p.resolved_output_dir() / f"{p.robot_type}_plan.yaml"
    slowest = None
    if rec is not None:
        write_text(path, robot_yaml(p, rec, outcome))
    else:
        path.unlink(missing_ok=True)  # an earlier run's recommendation no longer holds
        path = None
        if region:
            v = min(c["v_close_mm_s"] for c in region)
            slowest = (v, floor_pct(v))
    return Plan(outcome, region, rec, path, slowest, p.damage_strain_pct)


def robot_yaml(p: PlanConfig, rec: dict[str, Any], outcome: SweepOutcome) -> str:
    preset = get_preset(p.effort_preset)
    sigma = preset.sigma if p.sigma is None else p.sigma
    cert = by_stratum(outcome.rows)["certified (corner + broad)"]
    e0, e1 = rec["epsilon_pct"]
    lines = [
        f"# dsgrasp-plan {p.name}: k {p.k_min_n_per_m:g}-{p.k_max_n_per_m:g} N/m, D "
        f"{p.diameter_mm[0]:g}-{p.diameter_mm[1]:g} mm, sigma {sigma:g} {preset.units} "
        f"({p.effort_preset}), damage above {p.damage_strain_pct:g} %.",
        f"# Evidence: {cert['n']} simulated grasps in the certified strata, {cert['exceed']} "
        f"above their epsilon (95 % upper bound {cert['upper_95']:.1e});",
        f"# at {rec['v_close_mm_s']:g} mm/s, epsilon [{e0:.2f}, {e1:.2f}) %: {rec['n']} "
        f"trials, grasp {100 * rec['success']:.0f} %, no exceedance, no damage.",
        "# Merge into your robot config (configs/record_so101_dsgrasp.yaml). The robot checks",
        "# its own certified floor (its jaw map and goal grid add to the simulation's): if it",
        "# refuses, raise epsilon to the floor it names. Measure alpha and sigma first",
        "# (dsgrasp-calibrate-noise, docs/hardware.md).",
        "robot:",
        f"  type: {p.robot_type}",
        "  control:",
        f"    epsilon_pct: {rec['epsilon_pct_recommended']}  # floor {rec['floor_pct']} %",
        "    diameter_mm: auto",
        f"    min_diameter_mm: {p.diameter_mm[0]}",
        f"    max_diameter_mm: {p.diameter_mm[1]}",
        f"    k_min_n_per_m: {p.k_min_n_per_m}",
        f"    k_max_n_per_m: {p.k_max_n_per_m}",
        f"    v_close_mm_s: {rec['v_close_mm_s']}",
        "    detector:",
        f"      noise_sigma: {sigma:g}",
    ]
    return "\n".join(lines) + "\n"


def summary_lines(result: Plan) -> list[str]:
    lines = safe_region_lines(result.region)
    rec = result.recommended
    if rec is None:
        if result.slowest_floor is not None:
            v, floor = result.slowest_floor
            if floor > result.damage_strain_pct:
                lines.append(
                    f"the certified floor at the slowest close, {v:g} mm/s, is {floor:.3f} %: "
                    f"above the damage strain {result.damage_strain_pct:g} %"
                )
        lines.append(
            "no safe cell in these ranges: slow the close, calibrate a quieter sensor (a lower "
            "floor), widen epsilon_max_pct up to the damage strain, or raise n_trials for "
            "more evidence"
        )
    else:
        lines.append(
            f"recommended: v_close_mm_s={rec['v_close_mm_s']:g}, epsilon_pct="
            f"{rec['epsilon_pct_recommended']:g} -> {result.yaml_path}"
        )
    return lines
