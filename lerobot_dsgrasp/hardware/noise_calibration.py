"""Measure the gripper's effort noise on free closings and derive the contact threshold.

Paper 3.1: dI_th sits at 3-4 sigma of the measured free-closing noise (3.3 sigma here,
`control.threshold_from_noise`). A closing is driven by the robot's own gripper gate, so
its velocity-to-goal conversion is the robot's: the strain controller closes at the
configured v_close with a detector that cannot latch (threshold far above any reading), the
baseline taken at rest (close_during_warmup=false, the hardware procedure). Samples:

- at rest: the last N_warm ticks of the open phase, jaw still (what the hardware I0 is);
- moving: the closing ticks after `skip_ticks` (the start transient), until the gap reaches
  `stop_gap_mm` (before the jaw faces, or an object, touch).

sigma is the pooled within-closing standard deviation of the moving samples: the detector
compares against a per-grasp baseline, so a level that shifts between closings is not noise.
The mean moving-minus-rest offset is reported as well: with the baseline at rest, friction
while moving adds to I - I0, and a threshold must clear it as well as the noise.
"""

from __future__ import annotations

import dataclasses
import json
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lerobot_dsgrasp.control import (
    ControllerConfig,
    DetectorConfig,
    check_floor,
    detection_floor,
    threshold_from_noise,
)
from lerobot_dsgrasp.control.detector import DEFAULT_N_SIGMA
from lerobot_dsgrasp.control.validation import require_int_at_least, require_positive
from lerobot_dsgrasp.gripper import telemetry as tm

GRIPPER_POS = "gripper.pos"
ARM = tm.MOTORS[:-1]
UNREACHABLE = 1e9  # effort units: a detector threshold no reading reaches
MOTION_MM = 0.05  # the jaw has started closing once the gap shrank by this much


@dataclass
class NoiseProcedure:
    n_closings: int = 5  # per closing speed
    speeds_mm_s: list[float] = field(default_factory=lambda: [5.0])
    open_request: float | None = None  # gripper units; None: the robot's open_pos
    open_ticks: int = 25  # ticks to settle open before each closing
    open_units_per_tick: float = 1.0  # opening ramp, gripper units per tick
    skip_ticks: int = 5  # moving samples dropped after motion starts
    stop_gap_mm: float = 10.0  # end the closing here (sim: above the object in the jaws)
    max_ticks: int = 1500  # per closing, a guard against a jaw that does not move
    # The detector cannot latch here, so a jaw blocked by something between the faces would
    # be squeezed toward the closed end: stop (open, raise) once the gap has not shrunk for
    # this many ticks after the warm-up.
    stall_ticks: int = 25
    n_sigma: float = DEFAULT_N_SIGMA
    pace: bool = True  # hold each tick to the control period (real robots)

    def __post_init__(self) -> None:
        require_int_at_least("n_closings", self.n_closings, 2)
        if not self.speeds_mm_s:
            raise ValueError("speeds_mm_s=[] is invalid: expected at least one speed in mm/s")
        for v in self.speeds_mm_s:
            require_positive("speeds_mm_s[]", v, "mm/s")
        require_int_at_least("open_ticks", self.open_ticks, 1)
        require_positive("open_units_per_tick", self.open_units_per_tick, "gripper units")
        require_int_at_least("skip_ticks", self.skip_ticks, 0)
        require_positive("stop_gap_mm", self.stop_gap_mm, "mm")
        require_int_at_least("max_ticks", self.max_ticks, 10)
        require_int_at_least("stall_ticks", self.stall_ticks, 5)
        require_positive("n_sigma", self.n_sigma)


@dataclass
class Closing:
    speed_mm_s: float
    rest: np.ndarray
    moving: np.ndarray
    start_gap_mm: float
    end_gap_mm: float


@dataclass
class SpeedStats:
    speed_mm_s: float
    n_closings: int
    n_samples: int
    sigma: float  # pooled within-closing std of the moving samples
    sigma_rest: float
    baseline: float  # mean of the rest samples
    offset: float  # mean (moving - rest) level
    offset_spread: float  # std of the per-closing offsets


@dataclass
class NoiseResult:
    speeds: list[SpeedStats]
    sigma: float  # the largest over the speeds: the threshold must hold at each
    threshold: float  # n_sigma * sigma
    n_sigma: float
    robot_type: str
    measured_at: str

    def detector(self, base: DetectorConfig) -> DetectorConfig:
        return dataclasses.replace(base, threshold=self.threshold)


def _pooled_std(groups: list[np.ndarray]) -> float:
    num = sum(float(np.sum((g - g.mean()) ** 2)) for g in groups if g.size > 1)
    dof = sum(g.size - 1 for g in groups if g.size > 1)
    return float(np.sqrt(num / dof)) if dof > 0 else float("nan")


def stats(speed: float, closings: list[Closing]) -> SpeedStats:
    moving = [c.moving for c in closings]
    rest = [c.rest for c in closings]
    offsets = [c.moving.mean() - c.rest.mean() for c in closings if c.moving.size and c.rest.size]
    return SpeedStats(
        speed_mm_s=speed,
        n_closings=len(closings),
        n_samples=int(sum(m.size for m in moving)),
        sigma=_pooled_std(moving),
        sigma_rest=_pooled_std(rest),
        baseline=float(np.mean(np.concatenate(rest))) if rest else float("nan"),
        offset=float(np.mean(offsets)) if offsets else float("nan"),
        offset_spread=float(np.std(offsets)) if len(offsets) > 1 else float("nan"),
    )


def probe_control(control: ControllerConfig, speed_mm_s: float) -> ControllerConfig:
    """The robot's controller config for one free closing: no latch, baseline at rest, and
    the paper's law (a measurement, not a grasp: the budget law's guard would abort a close
    that cannot latch, which is the whole point here; the procedure stops it itself)."""
    return dataclasses.replace(
        control,
        method="strain",
        hold_law="paper",
        noise_margin_sigma=0.0,
        v_close_mm_s=speed_mm_s,
        v_persist_mm_s=None,
        allow_below_floor=True,
        close_during_warmup=False,
        timeout_ticks=10**6,
        detector=dataclasses.replace(control.detector, threshold=UNREACHABLE),
    )


def free_closing(robot, proc: NoiseProcedure, speed_mm_s: float, open_pos: float) -> Closing:
    """Open, rest, close through the gate until stop_gap_mm; returns the effort samples."""
    period = float(robot.config.control.control_period_s)
    next_t = [None]

    def tick(gripper: float, arm: dict) -> tuple[dict, dict]:
        if proc.pace:
            now = time.perf_counter()
            if next_t[0] is not None and now < next_t[0]:
                time.sleep(next_t[0] - now)
            next_t[0] = max(now, next_t[0] or now) + period
        obs = robot.get_observation()
        robot.send_action({**{f"{j}.pos": v for j, v in arm.items()}, GRIPPER_POS: gripper})
        return obs, arm

    # Open along a ramp: a servo overshooting a stepped open goal by more than the gate's
    # dead-band reads as a close request and would start a grasp. The ramp starts from the
    # goal in force (the previous closing's open goal), not from where the jaw is on its way
    # there: ramp requests behind that goal would be close requests.
    obs = robot.get_observation()
    pos = float(obs.get(tm.GRIPPER_GOAL, obs[GRIPPER_POS]))
    arm = {j: float(obs[f"{j}.pos"]) for j in ARM}
    while abs(open_pos - pos) > 1e-9:
        pos += float(np.clip(open_pos - pos, -proc.open_units_per_tick, proc.open_units_per_tick))
        obs, _ = tick(pos, arm)
    # Rest samples: the jaw open and still, as the hardware baseline I0 is taken. They are
    # read here rather than from the controller's warm-up phase, because the gate may have
    # engaged already (a jaw resting a hair more open than its goal reads as a close request).
    n_rest = int(robot.config.control.detector.n_warm)
    rest = []
    for i in range(max(proc.open_ticks, n_rest)):
        obs, _ = tick(open_pos, arm)
        if i >= max(proc.open_ticks, n_rest) - n_rest and obs[tm.FAULT] < 0.5:
            rest.append(obs[tm.EFFORT])
    # the gate closes toward the request, never past it: ask for the closed end
    closed = float(getattr(getattr(robot.config, "jaw", None), "closed_pos", 0.0))
    moving = []
    start_gap = float(obs[tm.GAP_MM])
    moving_ticks = 0
    progress_gap, progress_tick = start_gap, n_rest  # the warm-up holds the jaw at rest
    for t in range(proc.max_ticks):
        obs, _ = tick(closed, arm)
        if obs[tm.FAULT] > 0.5:
            continue
        gap = obs[tm.GAP_MM]
        if gap <= proc.stop_gap_mm:
            break
        if gap < progress_gap - MOTION_MM:
            progress_gap, progress_tick = gap, t
        elif t - progress_tick > proc.stall_ticks:
            _reopen(tick, open_pos, arm)
            raise RuntimeError(
                f"the jaw stopped closing at gap {gap:.1f} mm (no progress for "
                f"{proc.stall_ticks} ticks at {speed_mm_s} mm/s, stop_gap_mm="
                f"{proc.stop_gap_mm}); it was opened again. Is something between the jaws, "
                "or stop_gap_mm below the gap at which the faces touch?"
            )
        if gap > start_gap - MOTION_MM:
            continue  # not moving yet (the controller's warm-up at rest)
        moving_ticks += 1
        if moving_ticks > proc.skip_ticks:
            moving.append(obs[tm.EFFORT])
    else:
        _reopen(tick, open_pos, arm)
        raise RuntimeError(
            f"the jaw did not reach stop_gap_mm={proc.stop_gap_mm} within max_ticks="
            f"{proc.max_ticks} at {speed_mm_s} mm/s (gap {obs[tm.GAP_MM]:.1f} mm); is the "
            "gripper blocked or stop_gap_mm below its closed gap?"
        )
    end_gap = float(obs[tm.GAP_MM])
    _reopen(tick, open_pos, arm)
    if len(moving) < 10:
        raise RuntimeError(
            f"only {len(moving)} moving samples at {speed_mm_s} mm/s between gaps "
            f"{start_gap:.1f} and {end_gap:.1f} mm: open wider (open_request) or lower "
            "stop_gap_mm"
        )
    return Closing(speed_mm_s, np.asarray(rest), np.asarray(moving), start_gap, end_gap)


def _reopen(tick, open_pos: float, arm: dict) -> None:
    # An open request passes straight through the gate and ends the probe's grasp.
    for _ in range(3):
        tick(open_pos, arm)


def measure(make_robot, proc: NoiseProcedure, robot_type: str = "", progress=None) -> NoiseResult:
    """`make_robot(control)` returns a connected robot whose gate runs `control`."""
    per_speed = []
    for v in proc.speeds_mm_s:
        closings = []
        robot = make_robot(v)
        open_pos = (
            proc.open_request
            if proc.open_request is not None
            else float(getattr(robot.config, "open_pos", 50.0))
        )
        for _ in range(proc.n_closings):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the probe is below any floor on purpose
                closings.append(free_closing(robot, proc, v, open_pos))
            if progress is not None:
                progress()
        per_speed.append(stats(v, closings))
    sigma = max(s.sigma for s in per_speed)
    if not np.isfinite(sigma) or sigma <= 0:
        raise RuntimeError(
            f"the effort reading did not vary during {proc.n_closings} free closings per speed "
            f"(sigma={sigma!r}): is gripper.effort the servo's Present_Load? A constant reading "
            "cannot set a threshold"
        )
    return NoiseResult(
        speeds=per_speed,
        sigma=sigma,
        threshold=threshold_from_noise(sigma, proc.n_sigma),
        n_sigma=proc.n_sigma,
        robot_type=robot_type,
        measured_at=time.strftime("%Y-%m-%dT%H:%M:%S"),
    )


@dataclass
class FloorRow:
    speed_mm_s: float
    floor_k_min_pct: float  # the floor the controller checks epsilon against (binds at k_min)
    floor_k_max_pct: float  # the paper's formula at its evaluation point, k_max
    epsilon_ok: bool  # the configured epsilon is at or above that floor


def floor_table(control: ControllerConfig, threshold: float, speeds: list[float]) -> list[FloorRow]:
    """The floor with the measured threshold at each closing speed: the certified one for
    the budget law (control/certificate.py), the paper's (6.3) for its law; beside it the
    paper's formula at the stiffest object of the class."""
    d = control.diameter_m if control.diameter_m is not None else control.min_diameter_mm * 1e-3
    rows = []
    for v in speeds:
        vp = None if control.v_persist_mm_s is None else min(control.v_persist_mm_s, v)
        at_v = dataclasses.replace(
            control,
            method="strain",
            v_close_mm_s=v,
            v_persist_mm_s=vp,
            allow_below_floor=True,
            detector=dataclasses.replace(control.detector, threshold=threshold),
        )
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            floor = at_v.build().floor
        at_max = detection_floor(
            k=control.k_max_n_per_m,
            threshold=threshold,
            alpha=control.alpha,
            diameter_m=d,
            v_close=v * 1e-3,
            control_period_s=control.control_period_s,
            n_persist=control.detector.n_persist,
            v_persist=None if vp is None else vp * 1e-3,
        )
        rows.append(FloorRow(v, floor * 100, at_max * 100, control.epsilon >= floor))
    return rows


def speed_for_epsilon(control: ControllerConfig, threshold: float) -> float | None:
    """The fastest closing speed (mm/s) whose certified floor is at the configured epsilon."""
    d = control.diameter_m if control.diameter_m is not None else control.min_diameter_mm * 1e-3
    check = check_floor(
        epsilon=control.epsilon,
        threshold=threshold,
        alpha=control.alpha,
        k_min=control.k_min_n_per_m,
        k_max=control.k_max_n_per_m,
        diameter_m=d,
        v_close=control.v_close_mm_s * 1e-3,
        control_period_s=control.control_period_s,
        n_persist=control.detector.n_persist,
    )
    return None if check.v_close_needed is None else check.v_close_needed * 1e3


# -- the file the robot config loads -----------------------------------------------------------
def write_calibration(path: Path, result: NoiseResult, detector: DetectorConfig) -> None:
    """A YAML fragment shaped like a robot config (`robot.control.detector`), so it works as
    `--config_path` beside `--robot.type=...` (dsgrasp-trial, lerobot-record) or pasted into
    a record YAML; the measurement is in the comments and in a .json beside it."""
    lines = [
        f"# dsgrasp-calibrate-noise {result.measured_at}, robot {result.robot_type}",
        f"# free-closing effort noise sigma = {result.sigma:.4g} effort units "
        f"(max over {', '.join(f'{s.speed_mm_s:g}' for s in result.speeds)} mm/s)",
        f"# detector.threshold = {result.n_sigma:g} sigma; flag form: "
        f"--robot.control.detector.threshold={result.threshold:.6g}",
        "robot:",
        "  control:",
        "    detector:",
        f"      threshold: {result.threshold:.6g}",
        f"      n_warm: {detector.n_warm}",
        f"      n_persist: {detector.n_persist}",
    ]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    path.with_suffix(".json").write_text(json.dumps(dataclasses.asdict(result), indent=2) + "\n")


def load_calibration(path: str | Path) -> DetectorConfig:
    """The detector settings of a file written by write_calibration."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"noise calibration {str(path)!r} is not a file")
    try:
        data = yaml.safe_load(path.read_text())
        return DetectorConfig(**data["robot"]["control"]["detector"])
    except (yaml.YAMLError, KeyError, TypeError) as e:
        raise ValueError(
            f"noise calibration {str(path)!r} is not valid ({type(e).__name__}: {e}); expected "
            "robot.control.detector with threshold, n_warm, n_persist"
        ) from None
