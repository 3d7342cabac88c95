"""One simulated grasp-and-lift trial (paper sections 4.1 and 4.3).

`run_trial(TrialConfig(...)) -> TrialResult` is the unit the sweep is built from. A trial is
deterministic: the same config gives the same result bit for bit (the seed draws the cube
size when `diameter_mm` is None, the effort-noise sequence, and, on the realistic preset, the
object and the lift of sim/draws.py).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from lerobot_dsgrasp.control import StrainController, detection_floor
from lerobot_dsgrasp.control.faults import ABORTS

from . import draws
from .effort import get_preset
from .metrics import (
    EPS_REF_PCT,
    SuccessCriteria,
    carried_strain,
    classify_outcome,
    friction_margin,
    is_damaged,
    lift_outcome,
    strain_at_stop,
)
from .motion import WRIST_FLEX, lift_peak_accel_m_s2, lift_ticks_for_accel, shake_offsets
from .scene import GraspScene
from .scene_config import ObjectParams, SceneConfig
from .trial_config import CONTROL_PERIOD_S, TrialConfig, build_controller, draw_diameter_mm
from .trial_record import CLOSING, HOLD, LIFT, SHAKE, TOP_HOLD, Recorder, TrialResult

__all__ = ["CLOSING", "HOLD", "LIFT", "SHAKE", "TOP_HOLD", "TrialResult", "run_trial"]

# Seed streams: the effort noise (here), the cube size (sim.trial_config) and the realistic
# draws (sim.draws) are independent.
_STREAM_NOISE = 1
_SCENES: dict[tuple, GraspScene] = {}
_SCENES_BY_ARGS: dict[tuple[str | None, str], GraspScene] = {}
# The fixed pad "carries force" from this much on: the end of the push phase.
FIXED_CONTACT_N = 0.02


def get_scene(model_path: str | None = None, contact: str = "paper") -> GraspScene:
    """One compiled scene per (model, contact settings) and process, reused by every trial
    (compiling is ~0.7 s)."""
    # by the arguments first: checking a SceneConfig costs as much as a tenth of the tick loop
    scene = _SCENES_BY_ARGS.get((model_path, contact))
    if scene is not None:
        return scene
    cfg = SceneConfig(model_path=model_path, contact=contact)
    scene = _SCENES.get(cfg.key)
    if scene is None:
        scene = GraspScene(cfg)
        _SCENES[cfg.key] = scene
    _SCENES_BY_ARGS[(model_path, contact)] = scene
    return scene


def prepare_worker(model_path: str | None = None) -> None:
    """Compile the scene and warm its caches in a sweep worker before the first trial."""
    # The defaults off the dataclass, not a TrialConfig(): building one checks its budget-law
    # controller, whose latch model alone took half a second of every worker's start.
    defaults = TrialConfig.__dataclass_fields__
    scene = get_scene(model_path)
    scene.lift_path(defaults["lift_height_mm"].default * 1e-3, defaults["lift_ticks"].default)


def _slip(cube: tuple[np.ndarray, np.ndarray], grip: tuple[np.ndarray, np.ndarray]) -> float:
    """Change of the object's offset from the grasp centre between two instants (m)."""
    return float(np.linalg.norm((cube[1] - grip[1]) - (cube[0] - grip[0])))


def run_trial(cfg: TrialConfig) -> TrialResult:
    """Run one grasp-and-lift trial (paper 4.1 / 4.3) and measure it.

    Protocol, one control tick = 20 ms = 10 physics steps:
      1. the jaws start `opening_mm` wider than the object, which rests on the table against
         the fixed pad (GraspScene's docstring says why: both pads then carry the same force,
         and table friction never biases r_hook before lift-off), or, with `random_start`,
         anywhere between the jaws, so the moving pad pushes it across the table first;
      2. closing under the chosen controller; its baseline is taken during the early free
         closing (close_during_warmup); ends at commit, or at timeout after timeout_ticks;
      3. hold_ticks of hold with the arm still; strain at stop = median r_hook of the last 10;
      4. a minimum-jerk vertical lift of lift_height_mm over lift_ticks (or at a drawn peak
         acceleration), with gravity;
      5. shake_cycles of wrist_flex at the top (none by default);
      6. top_hold_ticks at the top; carried strain = median r_hook there, success checked at
         its end, and the outcome says why a failure failed (sim/metrics.py OUTCOMES).
    The controller runs unchanged on every tick of 2-6 (the law stays active after commit).
    A timed-out close still goes through 3-6, so its damage and success are measured too.
    Damage looks at every tick of the trial. Ticks are counted from the first closing sample.

    With record_trace, `trace` holds one entry per tick (the sample the controller saw and
    the true state at that instant): t_s, segment (CLOSING=0, HOLD=1, LIFT=2, SHAKE=3,
    TOP_HOLD=4), phase (controller Phase code), gap_m, effort, command_m_s, r_hat, f_hat_n,
    force_n, force_fixed_n, force_moving_n, r_hook (fractions), cube_z_m, gripper_z_m.
    """
    preset = get_preset(cfg.effort_preset)
    paper_d = draw_diameter_mm(cfg.seed) if cfg.diameter_mm is None else cfg.diameter_mm
    v_close = cfg.v_close_mm_s * 1e-3
    height = cfg.lift_height_mm * 1e-3

    def draw_for(n_warm: int) -> draws.TrialDraw:
        return draws.draw(
            cfg,
            diameter_mm=paper_d,
            auto_opening_m=max(0.002, (n_warm + 10) * v_close * CONTROL_PERIOD_S),
            warmup_travel_m=(n_warm + 2) * v_close * CONTROL_PERIOD_S,
            lift_ticks_for_accel=lambda a: lift_ticks_for_accel(height, a, CONTROL_PERIOD_S),
        )

    drawn = draw_for(10)
    diameter_mm = drawn.diameter_mm
    diameter_m = diameter_mm * 1e-3
    ctrl = build_controller(cfg, diameter_mm)
    ctrl.reset()
    if ctrl.detector.n_warm != 10:
        drawn = draw_for(ctrl.detector.n_warm)

    scene = get_scene(cfg.model_path, cfg.contact)
    scene.reset(
        ObjectParams(
            k_n_per_m=cfg.k_n_per_m,
            diameter_m=diameter_m,
            mass_kg=drawn.mass_kg,
            friction=drawn.friction,
            table_friction=drawn.table_friction,
            shape=drawn.shape,
            length_m=drawn.length_mm * 1e-3 if drawn.shape == "bar" else None,
            start_clearance_m=drawn.start_clearance_m,
        ),
        seed=[int(cfg.seed), _STREAM_NOISE],
        effort_preset=get_preset(preset, cfg.noise_scale),  # the sensor's true noise
        opening_m=drawn.opening_m,
    )
    rec = Recorder(cfg.record_trace, scene)
    state = ctrl.state
    watch = {"fixed_tick": -1, "push_peak": 0.0}
    arm_forces: list[bytes] = []  # the actuator forces each tick saw; their peak at the end
    # bound once: tick() is the sweep's inner loop, and attribute lookups add up there
    ctrl_step, rec_add, r_hook = ctrl.step, rec.add, rec.r_hook
    close_gripper, scene_step = scene.close_gripper, scene.step
    keep_arm_forces, actuator_forces = arm_forces.append, scene.actuator_forces

    def tick(segment: int) -> None:
        v = ctrl_step(scene.gap_m, scene.effort)
        rec_add(ctrl, segment)
        fixed, moving = scene.pad_forces
        if watch["fixed_tick"] < 0:
            if fixed > FIXED_CONTACT_N:
                watch["fixed_tick"] = len(r_hook) - 1
            elif moving > watch["push_peak"]:
                watch["push_peak"] = moving
        keep_arm_forces(actuator_forces())
        close_gripper(v)
        scene_step()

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
    hold_force = float(np.median(rec.force[-10:]))
    gripped = scene.pad_forces[0] > FIXED_CONTACT_N
    # 4. lift
    cube_start, gripper_start = scene.object_pos, scene.grasp_center_pos
    path = scene.lift_path(height, drawn.lift_ticks)
    for q in path:
        scene.set_arm_goal(q)
        tick(LIFT)
    cube_lift, gripper_lift = scene.object_pos, scene.grasp_center_pos
    # 5. shake
    shake_peak = 0.0
    if cfg.shake_cycles:
        amplitude = math.radians(cfg.shake_amplitude_deg)
        omega = 2.0 * math.pi * cfg.shake_frequency_hz
        shake_peak = amplitude * omega**2 * scene.planner.wrist_radius_m(path[-1])
        for offset in shake_offsets(
            cfg.shake_cycles, amplitude, cfg.shake_frequency_hz, CONTROL_PERIOD_S
        ):
            q = path[-1].copy()
            q[WRIST_FLEX] += offset
            scene.set_arm_goal(q)
            tick(SHAKE)
        scene.set_arm_goal(path[-1])
    cube_shake, gripper_shake = scene.object_pos, scene.grasp_center_pos
    # 6. top hold
    top_start = len(rec.r_hook)
    speeds = []
    for _ in range(cfg.top_hold_ticks):
        tick(TOP_HOLD)
        v = scene.object_velocity
        speeds.append(math.sqrt(v.dot(v)))  # np.linalg.norm's own sum, without its checks
    top_strain = np.asarray(rec.r_hook[top_start:])
    cube_end, gripper_end = scene.object_pos, scene.grasp_center_pos

    strain = np.asarray(rec.r_hook)
    criteria = SuccessCriteria(
        slip_tolerance_m=cfg.slip_tolerance_mm * 1e-3,
        settled_speed_m_s=cfg.settled_speed_mm_s * 1e-3,
    )
    lift = lift_outcome(
        np.stack([cube_start, cube_end]),
        np.stack([gripper_start, gripper_end]),
        np.asarray(speeds),
        criteria,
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

    fault_code = int(state.fault_code)  # the budget law's FaultCode (control/faults.py)
    latch_tick = -1 if state.latch_tick is None else int(state.latch_tick)
    lift_accel = lift_peak_accel_m_s2(height, drawn.lift_ticks * CONTROL_PERIOD_S)
    slip_lift = _slip((cube_start, cube_lift), (gripper_start, gripper_lift))
    slip_shake = _slip((cube_start, cube_shake), (gripper_start, gripper_shake))
    rise_ok = cube_lift[2] - cube_start[2] >= criteria.min_rise_fraction * (
        gripper_lift[2] - gripper_start[2]
    )
    outcome = classify_outcome(
        success=lift.success,
        aborted=bool(state.aborted) or fault_code in ABORTS,
        latched=latch_tick >= 0,
        timed_out=timed_out,
        gripped=bool(gripped),
        slip_lift_m=slip_lift,
        slip_shake_m=slip_shake,
        rise_ok=bool(rise_ok),
        slip_tolerance_m=criteria.slip_tolerance_m,
    )
    bound_force = EPS_REF_PCT / 100.0 * cfg.k_min_n_per_m * diameter_m
    fixed_tick = int(watch["fixed_tick"])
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
        contact_tick=latch_tick,
        commit_tick=commit_tick,
        peak_strain_pct=100.0 * float(strain.max()),
        cube_rise_mm=1e3 * lift.cube_rise_m,
        gripper_rise_mm=1e3 * lift.gripper_rise_m,
        gap_change_mm=1e3 * lift.slip_m,
        cube_speed_top_mm_s=1e3 * lift.top_speed_m_s,
        n_faults=int(state.n_faults),
        aborted=bool(state.aborted),
        push_tick=-1 if state.push_tick is None else int(state.push_tick),
        certified_floor_pct=certified_floor_pct,
        floor_pct=floor_pct,
        below_floor=below_floor,
        object_family=drawn.shape,
        object_length_mm=float(drawn.length_mm),
        object_mass_kg=float(drawn.mass_kg),
        pad_friction=float(drawn.friction),
        table_friction_used=float(drawn.table_friction),
        opening_used_mm=1e3 * drawn.opening_m,
        push_mm=1e3 * (drawn.start_clearance_m - draws.START_CLEARANCE_M),
        lift_peak_accel_m_s2=float(lift_accel),
        shake_peak_accel_m_s2=float(shake_peak),
        outcome=outcome,
        fault_code=fault_code,
        slip_lift_mm=1e3 * slip_lift,
        slip_shake_mm=1e3 * slip_shake,
        hold_force_n=hold_force,
        grip_margin=friction_margin(drawn.friction, hold_force, drawn.mass_kg, lift_accel),
        bound_margin=friction_margin(drawn.friction, bound_force, drawn.mass_kg, lift_accel),
        fixed_contact_tick=fixed_tick,
        push_force_peak_n=float(watch["push_peak"]),
        latched_during_push=bool(latch_tick >= 0 and (fixed_tick < 0 or latch_tick < fixed_tick)),
        arm_torque_peak_frac=scene.arm_torque_peak(arm_forces),
        sim_time_s=len(rec.r_hook) * CONTROL_PERIOD_S,
        trace=rec.arrays() if cfg.record_trace else None,
    )
