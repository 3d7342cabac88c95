"""The controller as a registered LeRobot robot-action ProcessorStep."""

from __future__ import annotations

import pytest
from lerobot.processor import (
    ProcessorStepRegistry,
    RobotProcessorPipeline,
    robot_action_observation_to_transition,
    transition_to_robot_action,
)

from lerobot_dsgrasp.control import ControllerConfig, detection_floor
from lerobot_dsgrasp.processor import STEP_NAME, DsgraspGripperStep
from lerobot_dsgrasp.sim.plant import HookeanPlant

ARM = {"shoulder_pan.pos": 1.0, "wrist_roll.pos": -2.0}


def pipeline(step):
    return RobotProcessorPipeline(
        steps=[step],
        to_transition=robot_action_observation_to_transition,
        to_output=transition_to_robot_action,
    )


def grasp(step, plant, request, ticks):
    """Drive an ideal position servo (jaw at its goal each tick) on a Hookean object."""
    pipe = pipeline(step)
    m_per_unit = step._jaw.m_per_unit
    trace = []
    for _ in range(ticks):
        gap, effort = plant.read()
        obs = {"gripper.pos": gap / m_per_unit, "gripper.effort": effort, **ARM}
        out = pipe(({"gripper.pos": request, **ARM}, obs))
        assert {k: out[k] for k in ARM} == ARM  # the arm passes untouched
        plant.gap_m = out["gripper.pos"] * m_per_unit
        trace.append((out["gripper.pos"], step.telemetry, plant.true_strain))
    return trace


def test_registered_under_its_name():
    assert ProcessorStepRegistry.get(STEP_NAME) is DsgraspGripperStep


@pytest.mark.parametrize("k", [2000.0, 6000.0])
def test_the_step_closes_to_the_bound_and_holds(k):
    cfg = ControllerConfig(epsilon_pct=1.5, diameter_mm=40.0)
    step = DsgraspGripperStep(control=cfg)
    plant = HookeanPlant(k=k, diameter_m=0.040, alpha=cfg.alpha, sigma=0.003, gap0_m=0.046)
    trace = grasp(step, plant, request=0.0, ticks=400)
    tel = trace[-1][1]
    assert tel["dsgrasp.contact"] == 1.0 and tel["dsgrasp.phase"] == 4.0
    assert tel["dsgrasp.fault_code"] == 0.0
    # certified under the paper's noise: the true strain never passes epsilon
    eps = cfg.epsilon_pct / 100
    assert max(t[2] for t in trace) <= eps
    floor = detection_floor(
        threshold=cfg.detector.threshold,
        alpha=cfg.alpha,
        k=k,
        diameter_m=0.040,
        v_close=cfg.v_close_mm_s * 1e-3,
        control_period_s=cfg.control_period_s,
        n_persist=cfg.detector.n_persist,
        v_persist=cfg.v_persist_mm_s * 1e-3,
    )
    assert trace[-1][2] > 0.5 * min(eps * cfg.k_min_n_per_m / k, floor)  # it did squeeze
    goals = [t[0] for t in trace[-20:]]
    assert max(goals) - min(goals) < 0.05


def test_open_request_passes_through_and_rearms():
    step = DsgraspGripperStep()
    plant = HookeanPlant(k=4000.0, diameter_m=0.040, alpha=0.025, sigma=0.003, gap0_m=0.046)
    grasp(step, plant, request=0.0, ticks=300)
    assert step.gate.active
    trace = grasp(step, plant, request=70.0, ticks=1)
    assert trace[-1][0] == 70.0 and not step.gate.active


def test_missing_effort_in_the_observation_is_a_clear_error():
    pipe = pipeline(DsgraspGripperStep())
    with pytest.raises(ValueError, match="gripper.effort"):
        pipe(({"gripper.pos": 0.0}, {"gripper.pos": 30.0}))


def test_nan_effort_never_closes_further():
    step = DsgraspGripperStep()
    pipe = pipeline(step)
    out = None
    for i in range(15):  # wider than the object, a jittering effort: the close is under way
        obs = {"gripper.pos": 45.0, "gripper.effort": 0.12 + 0.001 * (i % 3)}
        out = pipe(({"gripper.pos": 0.0}, obs))
    before = out["gripper.pos"]
    assert before < 45.0
    out = pipe(({"gripper.pos": 0.0}, {"gripper.pos": 45.0, "gripper.effort": float("nan")}))
    assert out["gripper.pos"] == before
    assert step.telemetry["dsgrasp.fault"] == 1.0


def test_save_and_load_through_the_registry(tmp_path):
    step = DsgraspGripperStep(
        controller="fixed_high", control=ControllerConfig(f_th_effort=0.2), open_deadband=2.0
    )
    pipeline(step).save_pretrained(tmp_path)
    back = RobotProcessorPipeline.from_pretrained(tmp_path, config_filename=_config_name(tmp_path))
    loaded = back.steps[0]
    assert isinstance(loaded, DsgraspGripperStep)
    assert loaded.get_config() == step.get_config()
    assert loaded.control.f_th_effort == 0.2 and loaded.control.method == "fixed_high"


def _config_name(directory) -> str:
    (name,) = [p.name for p in directory.glob("*.json")]
    return name


def test_a_sample_the_robot_rejected_is_not_acted_on():
    # so101_dsgrasp with controller=off reports the last good effort on a rejected sample,
    # with dsgrasp.fault = 1: the step must hold, not close on the stale value. The jaw starts
    # wider than the object (a start inside it is START_IN_CONTACT) and the effort jitters
    # (an exactly repeated reading is STUCK_EFFORT).
    step = DsgraspGripperStep()
    pipe = pipeline(step)

    def obs(i, fault=0.0):
        return {
            "gripper.pos": 45.0,
            "gripper.effort": 0.12 + 0.001 * (i % 3),
            "dsgrasp.fault": fault,
        }

    out = None
    for i in range(15):
        out = pipe(({"gripper.pos": 0.0}, obs(i)))
    before = out["gripper.pos"]
    assert before < 45.0 and step.telemetry["dsgrasp.fault_code"] == 0.0  # closing
    for i in range(3):
        out = pipe(({"gripper.pos": 0.0}, obs(i, fault=1.0)))
        assert out["gripper.pos"] == before
    assert step.telemetry["dsgrasp.fault"] == 1.0
    out = pipe(({"gripper.pos": 0.0}, obs(0)))
    assert out["gripper.pos"] < before  # a good sample resumes the close


def test_the_step_can_write_its_own_telemetry_sidecar(tmp_path):
    from lerobot_dsgrasp.gripper.sidecar import find_sessions, read_session

    step = DsgraspGripperStep(telemetry_sidecar=True, telemetry_dir=str(tmp_path))
    pipe = RobotProcessorPipeline(
        steps=[step],
        to_transition=robot_action_observation_to_transition,
        to_output=transition_to_robot_action,
    )
    for i in range(5):
        obs = {"gripper.pos": 40.0 - i, "gripper.effort": 0.1, "wrist_roll.pos": 1.0}
        pipe(({"gripper.pos": 0.0, "wrist_roll.pos": 1.0}, obs))
    (path,) = find_sessions(tmp_path)
    s = read_session(path)
    assert s.manifest["robot_type"] == "dsgrasp_gripper" and s.complete.sum() == 5
    assert s.state_names == ["gripper.pos", "gripper.effort", "wrist_roll.pos"]
    assert s.action[:, 0].tolist() == [0.0] * 5  # the request, not the bounded goal
    assert s.telemetry["dsgrasp.active"][-1] == 1.0
    assert not DsgraspGripperStep().telemetry_sidecar  # off unless asked for
