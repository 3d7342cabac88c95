"""One simulated grasp-and-lift trial (paper sections 4.1 and 4.3).

`run_trial(TrialConfig(...)) -> TrialResult` is the unit the sweep is built from. A trial is
deterministic: the same config gives the same result bit for bit (the seed draws the cube
size when `diameter_mm` is None and the effort-noise sequence).
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lerobot_dsgrasp.control import (
    ControllerConfig,
    DetectorConfig,
    GraspController,
    StrainController,
    detection_floor,
)

from .effort import get_preset
from .metrics import SuccessCriteria, carried_strain, is_damaged, lift_outcome, strain_at_stop
from .scene import GraspScene, ObjectParams, SceneConfig

CONTROL_PERIOD_S = 0.02
METHODS = ("strain", "fixed_low", "fixed_high")
EFFORT_PRESETS = ("paper", "feetech")
PAPER_DIAMETERS_MM = (35.0, 40.0, 45.0)


def _require(ok: bool, name: str, value: Any, accepted: str) -> None:
    if not ok:
        raise ValueError(f"TrialConfig.{name}={value!r} is invalid; accepted: {accepted}")


@dataclass
class TrialConfig:
    """Everything that defines one trial. Units are in the field names where not SI."""

    method: str = "strain"
    epsilon_pct: float = 1.5
    k_n_per_m: float = 4000.0
    # None: drawn per seed from PAPER_DIAMETERS_MM (paper 4.1).
    diameter_mm: float | None = None
    seed: int = 0
    effort_preset: str = "paper"
    v_close_mm_s: float = 5.0
    # None disables the slow-persistence refinement (paper 6.3).
    v_persist_mm_s: float | None = None
    record_trace: bool = False
    # None: the Menagerie SO-101 shipped in so101-nexus; else an MJCF of the same arm.
    model_path: str | None = None

    # Controller priors (the operator's k_min and the stiffest object class k_max).
    k_min_n_per_m: float = 2000.0
    k_max_n_per_m: float = 10000.0
    # fixed_high stop, effort units above contact; None = the preset's value
    # (paper: 0.10 A, feetech: 25 load units).
    f_th_effort: float | None = None
    # The paper's eps = 0.3 % row lies below the detection floor on purpose.
    allow_below_floor: bool = True
    # None: the control core's defaults (ControllerConfig).
    kp_mm_s_per_pct: float | None = None
    v_slow_mm_s: float | None = None
    # beyond the paper: hold this many warm-up noise sigmas below epsilon (0 = the paper's law)
    noise_margin_sigma: float = 0.0

    # Object and scene.
    cube_mass_kg: float = 0.05
    friction: float = 5.0
    table_friction: float = 0.0  # see GraspScene: a frictionless support, both pads equal

    # Protocol (paper 4.1 / 4.3), in 50 Hz control ticks.
    # Free jaw travel before contact; None: enough for the warm-up plus 10 ticks at v_close.
    opening_mm: float | None = None
    timeout_ticks: int = 500
    hold_ticks: int = 20
    lift_height_mm: float = 60.0
    lift_ticks: int = 75
    top_hold_ticks: int = 50

    # Metrics (paper 4.3).
    damage_strain_pct: float = 1.5
    damage_ticks: int = 5
    slip_tolerance_mm: float = 5.0
    settled_speed_mm_s: float = 5.0

    def __post_init__(self) -> None:
        _require(self.method in METHODS, "method", self.method, " | ".join(METHODS))
        _require(
            self.effort_preset in EFFORT_PRESETS,
            "effort_preset",
            self.effort_preset,
            " | ".join(EFFORT_PRESETS),
        )
        _require(
            np.isfinite(self.epsilon_pct) and self.epsilon_pct > 0,
            "epsilon_pct",
            self.epsilon_pct,
            "a finite percentage > 0",
        )
        _require(
            np.isfinite(self.k_n_per_m) and self.k_n_per_m > 0,
            "k_n_per_m",
            self.k_n_per_m,
            "a finite stiffness > 0 N/m",
        )
        if self.diameter_mm is not None:
            _require(
                np.isfinite(self.diameter_mm) and 30.0 <= self.diameter_mm <= 50.0,
                "diameter_mm",
                self.diameter_mm,
                "None (drawn from 35/40/45) or a cube side in [30, 50] mm",
            )
        _require(
            isinstance(self.seed, int | np.integer) and self.seed >= 0,
            "seed",
            self.seed,
            "an integer >= 0",
        )
        _require(
            np.isfinite(self.v_close_mm_s) and 0 < self.v_close_mm_s <= 50,
            "v_close_mm_s",
            self.v_close_mm_s,
            "a closing speed in (0, 50] mm/s",
        )
        if self.v_persist_mm_s is not None:
            _require(
                np.isfinite(self.v_persist_mm_s) and 0 < self.v_persist_mm_s <= self.v_close_mm_s,
                "v_persist_mm_s",
                self.v_persist_mm_s,
                "None or a speed in (0, v_close_mm_s] mm/s",
            )
        for name in (
            "k_min_n_per_m",
            "k_max_n_per_m",
            "cube_mass_kg",
            "friction",
            "slip_tolerance_mm",
            "settled_speed_mm_s",
        ):
            value = getattr(self, name)
            _require(np.isfinite(value) and value > 0, name, value, "a finite value > 0")
        _require(
            self.k_max_n_per_m >= self.k_min_n_per_m,
            "k_max_n_per_m",
            self.k_max_n_per_m,
            f"a stiffness >= k_min_n_per_m={self.k_min_n_per_m}",
        )
        _require(
            np.isfinite(self.table_friction) and self.table_friction >= 0,
            "table_friction",
            self.table_friction,
            "a finite value >= 0",
        )
        _require(
            np.isfinite(self.noise_margin_sigma) and self.noise_margin_sigma >= 0,
            "noise_margin_sigma",
            self.noise_margin_sigma,
            "a finite value >= 0",
        )
        for name in ("kp_mm_s_per_pct", "v_slow_mm_s"):
            value = getattr(self, name)
            if value is not None:
                _require(np.isfinite(value) and value > 0, name, value, "None or a value > 0")
        if self.opening_mm is not None:
            _require(
                np.isfinite(self.opening_mm) and 0 < self.opening_mm <= 30,
                "opening_mm",
                self.opening_mm,
                "None or a free travel in (0, 30] mm",
            )
        if self.f_th_effort is not None:
            _require(
                np.isfinite(self.f_th_effort) and self.f_th_effort >= 0,
                "f_th_effort",
                self.f_th_effort,
                "None or a finite effort >= 0",
            )
        for name in ("timeout_ticks", "lift_ticks", "top_hold_ticks"):
            value = getattr(self, name)
            _require(isinstance(value, int) and value >= 1, name, value, "an integer >= 1")
        _require(
            isinstance(self.hold_ticks, int) and self.hold_ticks >= 10,
            "hold_ticks",
            self.hold_ticks,
            "an integer >= 10 (strain at stop is the median of the last 10)",
        )
        _require(
            np.isfinite(self.lift_height_mm) and 0 < self.lift_height_mm <= 150,
            "lift_height_mm",
            self.lift_height_mm,
            "a lift in (0, 150] mm",
        )
        _require(
            np.isfinite(self.damage_strain_pct) and self.damage_strain_pct > 0,
            "damage_strain_pct",
            self.damage_strain_pct,
            "a percentage > 0",
        )
        _require(
            isinstance(self.damage_ticks, int) and self.damage_ticks >= 1,
            "damage_ticks",
            self.damage_ticks,
            "an integer >= 1",
        )
        # The controller's own checks (v_slow <= v_close, kp against one-tick overshoot, the
        # floor when allow_below_floor is off) at the strictest cube a seed may draw, so a
        # sweep fails before its first trial instead of in every one of them.
        try:
            build_controller(
                self, min(PAPER_DIAMETERS_MM) if self.diameter_mm is None else self.diameter_mm
            )
        except ValueError as err:
            raise ValueError(f"TrialConfig.{err}") from None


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
    floor_pct: float = float("nan")  # detection floor at this k, D, v (strain method only)
    # epsilon below the controller's certified floor (over [k_min, k_max], at this D): allowed,
    # not certified
    below_floor: bool = False
    trace: dict[str, np.ndarray] | None = field(default=None, repr=False)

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


def draw_diameter_mm(seed: int) -> float:
    """The cube side a seed draws from PAPER_DIAMETERS_MM (same for every k, eps and method)."""
    rng = np.random.default_rng([int(seed), _STREAM_DIAMETER])
    return PAPER_DIAMETERS_MM[int(rng.integers(len(PAPER_DIAMETERS_MM)))]


_STREAM_DIAMETER = 0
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


def build_controller(cfg: TrialConfig, diameter_mm: float) -> GraspController:
    """The control core's controller for this trial, unchanged, fed the trial's D."""
    preset = get_preset(cfg.effort_preset)
    overrides: dict[str, Any] = {}
    if cfg.kp_mm_s_per_pct is not None:
        overrides["kp_mm_s_per_pct"] = cfg.kp_mm_s_per_pct
    if cfg.v_slow_mm_s is not None:
        overrides["v_slow_mm_s"] = cfg.v_slow_mm_s
    ccfg = ControllerConfig(
        method=cfg.method,
        epsilon_pct=cfg.epsilon_pct,
        diameter_mm=diameter_mm,
        k_min_n_per_m=cfg.k_min_n_per_m,
        k_max_n_per_m=cfg.k_max_n_per_m,
        alpha=preset.alpha,
        detector=DetectorConfig(threshold=preset.threshold, n_warm=10, n_persist=3),
        v_close_mm_s=cfg.v_close_mm_s,
        v_persist_mm_s=cfg.v_persist_mm_s,
        f_th_effort=preset.f_th_effort if cfg.f_th_effort is None else cfg.f_th_effort,
        control_period_s=CONTROL_PERIOD_S,
        timeout_ticks=cfg.timeout_ticks,
        close_during_warmup=True,  # sim: baseline during early free closing (paper 3.1)
        allow_below_floor=cfg.allow_below_floor,
        noise_margin_sigma=cfg.noise_margin_sigma,
        **overrides,
    )
    with warnings.catch_warnings():
        # below-floor epsilons are the point of some sweep rows; the result records it
        warnings.simplefilter("ignore")
        return ccfg.build()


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
    )
    rec = _Recorder(cfg.record_trace)
    state = ctrl.state

    def tick(segment: int) -> None:
        v = ctrl.step(scene.gap_m, scene.effort)
        rec.add(scene, ctrl, segment)
        scene.close_gripper(v)
        scene.step()

    # 2. closing (the cap only guards against a controller that stopped counting ticks)
    while not (state.committed or state.timed_out) and len(rec.r_hook) < 2 * cfg.timeout_ticks:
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
    floor_pct = float("nan")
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
        below_floor = bool(cfg.epsilon_pct / 100.0 < ctrl.floor_check(cfg.epsilon_pct / 100).floor)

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
        floor_pct=floor_pct,
        below_floor=below_floor,
        trace=rec.arrays() if cfg.record_trace else None,
    )
