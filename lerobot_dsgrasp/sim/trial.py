"""One simulated grasp-and-lift trial (paper sections 4.1 and 4.3).

`run_trial(TrialConfig(...)) -> TrialResult` is the unit the sweep is built from. A trial is
deterministic: the same config gives the same result bit for bit (the seed draws the cube
size when `diameter_mm` is None and the effort-noise sequence).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lerobot_dsgrasp.control import GraspController, StrainController, detection_floor

from .effort import get_preset
from .metrics import SuccessCriteria, carried_strain, is_damaged, lift_outcome, strain_at_stop
from .scene import GraspScene
from .scene_config import ObjectParams, SceneConfig
from .trial_config import CONTROL_PERIOD_S, TrialConfig, build_controller, draw_diameter_mm


@dataclass
class TrialResult(TrialConfig):
    """The config's fields plus what the trial measured.

    Strains are percent. Ticks are 50 Hz control ticks counted from the start of closing;
    -1 means "never happened". Values that could not be measured (for example carried strain
    of a trial that timed out before the lift) are NaN.
    """

    cube_diameter_mm: float = float("nan")  # the D actually used (drawn when diameter_mm=None)
    success: bool = False
    strain_at_stop_pct: float = float("nan")
    carried_strain_pct: float = float("nan")
    damage: bool = False
    timeout: bool = False
    grip_force_n: float = float("nan")  # true pad-cube force at the end of closing
    closing_time_s: float = float("nan")
    contact_tick: int = -1
    commit_tick: int = -1
    peak_strain_pct: float = float("nan")
    cube_rise_mm: float = float("nan")
    gripper_rise_mm: float = float("nan")
    gap_change_mm: float = float("nan")
    cube_speed_top_mm_s: float = float("nan")
    n_faults: int = 0
    fault_code: int = 0  # control.FaultCode at the end of the trial (budget law)
    aborted: bool = False  # the budget law aborted the close before a latch
    certified_floor_pct: float | None = None  # the budget law's certified floor at this D
    floor_pct: float = float("nan")  # detection floor at this k, D, v (strain method only)
    # epsilon below the controller's certified floor (over [k_min, k_max], at this D): allowed,
    # not certified
    below_floor: bool = False
    trace: dict[str, np.ndarray] | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        pass  # a result: its config was checked when the trial was built

    def as_row(self) -> dict[str, Any]:
        """All fields but the trace, as plain Python scalars (None stays None)."""
        row: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            if f.name == "trace":
                continue
            value = getattr(self, f.name)
            if isinstance(value, np.generic):
                value = value.item()
            row[f.name] = value
        return row


# Seed streams: the effort noise (here) and the cube size (sim.trial_config) draw independently.
_STREAM_NOISE = 1
_SCENES: dict[str | None, GraspScene] = {}


def get_scene(model_path: str | None = None) -> GraspScene:
    """One compiled scene per model and process, reused by every trial (compiling is ~0.7 s)."""
    scene = _SCENES.get(model_path)
    if scene is None:
        scene = GraspScene(SceneConfig(model_path=model_path))
        _SCENES[model_path] = scene
    return scene


def prepare_worker(model_path: str | None = None) -> None:
    """Compile the scene and warm its caches in a sweep worker before the first trial."""
    defaults = TrialConfig()
    scene = get_scene(model_path)
    scene.lift_path(defaults.lift_height_mm * 1e-3, defaults.lift_ticks)


class _Recorder:
    """Per-tick samples as Python lists (cheap to append), arrays at the end."""

    KEYS = (
        "segment",
        "phase",
        "gap_m",
        "effort",
        "command_m_s",
        "r_hat",
        "f_hat_n",
        "force_n",
        "force_fixed_n",
        "force_moving_n",
        "r_hook",
        "cube_z_m",
        "gripper_z_m",
    )

    def __init__(self, full: bool):
        self.full = full
        self.r_hook: list[float] = []
        self.force: list[float] = []
        self.cols: dict[str, list[float]] = {k: [] for k in self.KEYS} if full else {}

    def add(self, scene: GraspScene, ctrl: GraspController, segment: int) -> None:
        r = scene.true_strain
        self.r_hook.append(r)
        self.force.append(scene.force_n)
        if not self.full:
            return
        s = ctrl.state
        c = self.cols
        c["segment"].append(segment)
        c["phase"].append(int(s.phase))
        c["gap_m"].append(s.gap_m)
        c["effort"].append(s.effort)
        c["command_m_s"].append(s.command)
        c["r_hat"].append(s.r_hat)
        c["f_hat_n"].append(s.f_hat)
        c["force_n"].append(scene.force_n)
        c["force_fixed_n"].append(scene.pad_forces[0])
        c["force_moving_n"].append(scene.pad_forces[1])
        c["r_hook"].append(r)
        c["cube_z_m"].append(float(scene.data.qpos[scene._cube_qadr + 2]))
        c["gripper_z_m"].append(float(scene.grasp_center_pos[2]))

    def arrays(self) -> dict[str, np.ndarray]:
        out = {k: np.asarray(v) for k, v in self.cols.items()}
        out["t_s"] = np.arange(len(self.r_hook)) * CONTROL_PERIOD_S
        return out


# trace["segment"] codes
CLOSING, HOLD, LIFT, TOP_HOLD = 0, 1, 2, 3


def run_trial(cfg: TrialConfig) -> TrialResult:
    """Run one grasp-and-lift trial (paper 4.1 / 4.3) and measure it.

    Protocol, one control tick = 20 ms = 10 physics steps:
      1. the jaws start `opening_mm` wider than the cube, which rests on the table against the
         fixed pad (GraspScene's docstring says why: both pads then carry the same force, and
         table friction never biases r_hook before lift-off);
      2. closing under the chosen controller; its baseline is taken during the early free
         closing (close_during_warmup); ends at commit, or at timeout after timeout_ticks;
      3. hold_ticks of hold with the arm still; strain at stop = median r_hook of the last 10;
      4. a minimum-jerk vertical lift of lift_height_mm over lift_ticks, with gravity;
      5. top_hold_ticks at the top; carried strain = median r_hook there, success checked at
         its end.
    The controller runs unchanged on every tick of 2-5 (the law stays active after commit).
    A timed-out close still goes through 3-5, so its damage and success are measured too.
    Damage looks at every tick of the trial. Ticks are counted from the first closing sample.
    Deterministic: the seed draws D (when diameter_mm is None) and the effort noise.

    With record_trace, `trace` holds one entry per tick (the sample the controller saw and
    the true state at that instant): t_s, segment (CLOSING=0, HOLD=1, LIFT=2, TOP_HOLD=3),
    phase (controller Phase code), gap_m, effort, command_m_s, r_hat, f_hat_n, force_n,
    force_fixed_n, force_moving_n, r_hook (fractions), cube_z_m, gripper_z_m.
    """
    preset = get_preset(cfg.effort_preset)
    diameter_mm = draw_diameter_mm(cfg.seed) if cfg.diameter_mm is None else cfg.diameter_mm
    diameter_m = diameter_mm * 1e-3
    v_close = cfg.v_close_mm_s * 1e-3
    ctrl = build_controller(cfg, diameter_mm)
    ctrl.reset()
    n_warm = ctrl.detector.n_warm

    scene = get_scene(cfg.model_path)
    if cfg.opening_mm is None:
        opening_m = max(0.002, (n_warm + 10) * v_close * CONTROL_PERIOD_S)
    else:
        opening_m = cfg.opening_mm * 1e-3
    scene.reset(
        ObjectParams(
            k_n_per_m=cfg.k_n_per_m,
            diameter_m=diameter_m,
            mass_kg=cfg.cube_mass_kg,
            friction=cfg.friction,
            table_friction=cfg.table_friction,
        ),
        seed=[int(cfg.seed), _STREAM_NOISE],
        effort_preset=preset.name,
        opening_m=opening_m,
        noise_scale=cfg.noise_scale,
    )
    rec = _Recorder(cfg.record_trace)
    state = ctrl.state

    def tick(segment: int) -> None:
        v = ctrl.step(scene.gap_m, scene.effort)
        rec.add(scene, ctrl, segment)
        scene.close_gripper(v)
        scene.step()

    # 2. closing (the cap only guards against a controller that stopped counting ticks)
    while (
        not (state.committed or state.timed_out or state.aborted)
        and len(rec.r_hook) < 2 * cfg.timeout_ticks
    ):
        tick(CLOSING)
    end_of_closing = len(rec.r_hook) - 1
    grip_force = rec.force[end_of_closing]
    # Read now: the law stays active, so a close that timed out may still commit in the hold.
    timed_out = bool(state.timed_out and not state.committed)
    commit_tick = -1 if state.commit_tick is None else int(state.commit_tick)
    # 3. hold
    hold_start = len(rec.r_hook)
    for _ in range(cfg.hold_ticks):
        tick(HOLD)
    hold_strain = np.asarray(rec.r_hook[hold_start:])
    # 4. lift
    cube_start = scene.object_pos
    gripper_start = scene.grasp_center_pos
    for q in scene.lift_path(cfg.lift_height_mm * 1e-3, cfg.lift_ticks):
        scene.set_arm_goal(q)
        tick(LIFT)
    # 5. top hold
    top_start = len(rec.r_hook)
    speeds = []
    for _ in range(cfg.top_hold_ticks):
        tick(TOP_HOLD)
        speeds.append(float(np.linalg.norm(scene.object_velocity)))
    top_strain = np.asarray(rec.r_hook[top_start:])
    cube_end = scene.object_pos
    gripper_end = scene.grasp_center_pos

    strain = np.asarray(rec.r_hook)
    lift = lift_outcome(
        np.stack([cube_start, cube_end]),
        np.stack([gripper_start, gripper_end]),
        np.asarray(speeds),
        SuccessCriteria(
            slip_tolerance_m=cfg.slip_tolerance_mm * 1e-3,
            settled_speed_m_s=cfg.settled_speed_mm_s * 1e-3,
        ),
    )
    floor_pct, certified_floor_pct = float("nan"), None
    below_floor = False
    if isinstance(ctrl, StrainController):
        det = ctrl.detector
        floor_pct = 100.0 * detection_floor(
            threshold=det.threshold,
            alpha=ctrl.alpha,
            k=cfg.k_n_per_m,
            diameter_m=diameter_m,
            v_close=ctrl.v_close,
            control_period_s=ctrl.control_period_s,
            n_persist=det.n_persist,
            v_persist=ctrl.v_persist,
        )
        below_floor = bool(cfg.epsilon_pct / 100.0 < ctrl.floor)
        parts = ctrl.floor_parts()
        if parts is not None:
            certified_floor_pct = 100.0 * parts.total

    fields = {f.name: getattr(cfg, f.name) for f in dataclasses.fields(TrialConfig)}
    return TrialResult(
        **fields,
        cube_diameter_mm=float(diameter_mm),
        success=lift.success,
        strain_at_stop_pct=100.0 * strain_at_stop(hold_strain),
        carried_strain_pct=100.0 * carried_strain(top_strain),
        damage=is_damaged(strain, cfg.damage_strain_pct / 100.0, cfg.damage_ticks),
        timeout=timed_out,
        grip_force_n=float(grip_force),
        closing_time_s=(end_of_closing + 1) * CONTROL_PERIOD_S,
        contact_tick=-1 if state.latch_tick is None else int(state.latch_tick),
        commit_tick=commit_tick,
        peak_strain_pct=100.0 * float(strain.max()),
        cube_rise_mm=1e3 * lift.cube_rise_m,
        gripper_rise_mm=1e3 * lift.gripper_rise_m,
        gap_change_mm=1e3 * lift.slip_m,
        cube_speed_top_mm_s=1e3 * lift.top_speed_m_s,
        n_faults=int(state.n_faults),
        fault_code=int(state.fault_code),
        aborted=bool(state.aborted),
        certified_floor_pct=certified_floor_pct,
        floor_pct=floor_pct,
        below_floor=below_floor,
        trace=rec.arrays() if cfg.record_trace else None,
    )
