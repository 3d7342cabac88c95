"""Measure the gripper's effort on free closings: noise, rest level, free-closing offset, sign.

A closing is driven by the robot's own gripper gate (hardware/probe.py): the strain controller
closes at the configured v_close with a detector that cannot latch, the baseline taken at rest
(close_during_warmup=false, the hardware procedure). Samples:

- at rest: the last N_warm ticks of the open phase, jaw still (what the hardware I0 is), once
  per closing and once per extra arm pose of `procedure.poses`;
- moving: the closing ticks after `skip_ticks` (the start transient), until the gap reaches
  `stop_gap_mm` (before the jaw faces, or an object, touch).

What it derives (docs/hardware.md, step 2, gives the reasons):

- noise_sigma: the pooled within-closing standard deviation of the moving samples, the largest
  over the speeds (the detector compares against a per-grasp baseline, so a level that shifts
  between closings is not noise);
- free_closing_offset: the moving level minus the rest level, per closing. Written: the
  smallest over the speeds (the certificate's conservative side); the threshold clears the
  largest: threshold = max(largest offset, 0) + n_sigma sigma;
- rest_level (mean of the rest samples) and rest_allowance = R + z se, R the largest distance
  of one rest group's baseline from the rest level (closings and poses), se the standard error
  of one grasp's baseline estimator (1.25 sigma_rest / sqrt(N_warm) for the median), z = 4.89
  (two-sided 1e-6, the guard's false-alarm rate), at least one effort quantum;
- the effort sign: free closing loads the motor the way a squeeze does (it drives the jaw
  closed against friction), so an offset clearly below zero means the servo reports squeezing
  as negative: the file then carries the flipped effort_sign and every signed level in the
  frame of that sign (the offset becomes positive);
- effort_quantum: 1 when every reading is a whole number (Feetech load units), else 0.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from lerobot_dsgrasp.control import DetectorConfig
from lerobot_dsgrasp.control.certificate import BASELINE_SE_FACTOR
from lerobot_dsgrasp.control.detector import DEFAULT_N_SIGMA
from lerobot_dsgrasp.control.gaussian import normal_isf
from lerobot_dsgrasp.control.guard import FALSE_ALARM, SIGN_CHECK_TICKS
from lerobot_dsgrasp.control.validation import (
    require_in_range,
    require_int_at_least,
    require_positive,
)
from lerobot_dsgrasp.gripper import telemetry as tm

from . import calibration_file as cf
from . import noise_model as nm
from .floor_report import FloorRow as FloorRow
from .floor_report import floor_table as floor_table
from .floor_report import speed_for_epsilon as speed_for_epsilon
from .noise_record import file_sign as file_sign
from .noise_record import load_calibration as load_calibration
from .noise_record import write_calibration as write_calibration
from .probe import (
    ARM,
    MOTION_MM,
    Ticker,
    closed_request,
    effort_units,
    open_request,
    quiet_probe,
    reopened_on_interrupt,
    robot_sign,
)
from .probe import GRIPPER_POS as GRIPPER_POS
from .probe import UNREACHABLE as UNREACHABLE
from .probe import probe_control as probe_control

# Efforts kept around the motion's onset (the effort's delay, hardware/noise_model.py)
ONSET_LEAD, ONSET_TICKS = 3, 8
# Rest-allowance margin: a new grasp's baseline noise, two-sided at the guard's false alarm.
Z_REST = normal_isf(FALSE_ALARM / 2.0)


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
    n_sigma: float = DEFAULT_N_SIGMA  # threshold = offset + n_sigma sigma (3.3 at least)
    # Extra arm poses for the rest level (joint -> degrees, offsets from the starting pose),
    # visited after the closings with the jaw open; [] measures the starting pose only.
    poses: list[dict[str, float]] = field(default_factory=list)
    pose_ticks: int = 100  # ticks to move between poses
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
        require_in_range("n_sigma", self.n_sigma, cf.MIN_N_SIGMA, 10.0, "sigmas", False)
        for pose in self.poses:
            for joint, deg in pose.items():
                if joint not in ARM:
                    raise ValueError(
                        f"poses[] joint {joint!r} is invalid: expected one of {', '.join(ARM)}"
                    )
                require_in_range(f"poses[].{joint}", deg, -90.0, 90.0, "degrees")
        require_int_at_least("pose_ticks", self.pose_ticks, 1)


@dataclass
class Closing:
    speed_mm_s: float
    rest: np.ndarray
    moving: np.ndarray
    start_gap_mm: float
    end_gap_mm: float
    onset: np.ndarray = field(default_factory=lambda: np.zeros(0))  # ONSET_LEAD before motion on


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
    offsets: list[float] = field(default_factory=list)  # per closing


@dataclass
class NoiseResult:
    """All levels in the frame of the robot the closings ran on (`robot_sign`)."""

    speeds: list[SpeedStats]
    sigma: float  # the largest over the speeds: the threshold must hold at each
    threshold: float  # in the written frame: max(offset_max, 0) + n_sigma * sigma
    n_sigma: float
    robot_type: str
    measured_at: str
    sigma_rest: float = float("nan")
    rest_level: float = float("nan")  # mean of every rest sample
    rest_spread: float = 0.0  # R: the largest |group baseline - rest_level|
    rest_allowance: float = float("nan")
    rest_groups: list[float] = field(default_factory=list)  # one baseline per closing / pose
    offset_mean: float = 0.0  # over every closing
    offset_se: float = 0.0
    sign_observed: int = 0  # +1 / -1: the offset's sign is clear; 0: not determined
    robot_sign: float = 1.0
    quantum: float = 0.0
    units: str = ""
    n_warm: int = 10
    n_persist: int = 3
    # the admitted model's measured sizes (hardware/noise_model.py)
    rho: float = 0.0
    rho_upper: float = 0.0
    session_drift_sigmas: float = 0.0
    delay_ticks: int | None = None
    n_samples: int = 0

    def detector(self, base: DetectorConfig) -> DetectorConfig:
        return dataclasses.replace(base, threshold=self.threshold)

    def values(self, flip: float) -> dict:
        """The file's robot.control.detector fields in the frame robot_sign * flip."""
        offsets = [flip * s.offset for s in self.speeds]
        sigma = cf.round_up(self.sigma)
        offset_min = cf.round_down(min(offsets))
        return {
            "control.detector.noise_sigma": sigma,
            "control.detector.threshold": cf.recommended_threshold(
                cf.round_up(max(offsets)), sigma, self.n_sigma
            ),
            "control.detector.free_closing_offset": offset_min,
            "control.detector.rest_level": round(flip * self.rest_level, 4),
            "control.detector.rest_allowance": cf.round_up(self.rest_allowance),
            "control.detector.effort_quantum": self.quantum,
            "control.detector.n_warm": self.n_warm,
            "control.detector.n_persist": self.n_persist,
            **nm.admitted_values(
                rho=self.rho,
                rho_upper=self.rho_upper,
                drift_sigmas=self.session_drift_sigmas,
                delay_ticks=self.delay_ticks,
                quantum=self.quantum,
                n_samples=self.n_samples,
            ),
        }


def _pooled_std(groups: list[np.ndarray]) -> float:
    num = sum(float(np.sum((g - g.mean()) ** 2)) for g in groups if g.size > 1)
    dof = sum(g.size - 1 for g in groups if g.size > 1)
    return float(np.sqrt(num / dof)) if dof > 0 else float("nan")


def stats(speed: float, closings: list[Closing]) -> SpeedStats:
    moving = [c.moving for c in closings]
    rest = [c.rest for c in closings]
    offsets = [
        float(c.moving.mean() - c.rest.mean()) for c in closings if c.moving.size and c.rest.size
    ]
    return SpeedStats(
        speed_mm_s=speed,
        n_closings=len(closings),
        n_samples=int(sum(m.size for m in moving)),
        sigma=_pooled_std(moving),
        sigma_rest=_pooled_std(rest),
        baseline=float(np.mean(np.concatenate(rest))) if rest else float("nan"),
        offset=float(np.mean(offsets)) if offsets else float("nan"),
        offset_spread=float(np.std(offsets)) if len(offsets) > 1 else float("nan"),
        offsets=offsets,
    )


def _rest(tick: Ticker, open_pos: float, n_ticks: int, n_rest: int) -> list[float]:
    # Rest samples: the jaw open and still, as the hardware baseline I0 is taken. Read here
    # rather than from the controller's warm-up phase, because the gate may have engaged
    # already (a jaw resting a hair more open than its goal reads as a close request).
    rest = []
    for i in range(max(n_ticks, n_rest)):
        obs = tick(open_pos)
        if i >= max(n_ticks, n_rest) - n_rest and obs[tm.FAULT] < 0.5:
            rest.append(obs[tm.EFFORT])
    return rest


def free_closing(robot, proc: NoiseProcedure, speed_mm_s: float, open_pos: float) -> Closing:
    """Open, rest, close through the gate until stop_gap_mm; returns the effort samples."""
    tick = Ticker(robot, proc.pace)
    tick.ramp_gripper(open_pos, proc.open_units_per_tick)
    n_rest = int(robot.config.control.detector.n_warm)
    rest = _rest(tick, open_pos, proc.open_ticks, n_rest)
    closed = closed_request(robot.config)
    moving, onset = [], []
    obs = tick.obs
    start_gap = float(obs[tm.GAP_MM])
    moving_ticks = 0
    progress_gap, progress_tick = start_gap, n_rest  # the warm-up holds the jaw at rest
    for t in range(proc.max_ticks):
        obs = tick(closed)
        if obs[tm.FAULT] > 0.5:
            continue
        gap = obs[tm.GAP_MM]
        if gap <= proc.stop_gap_mm:
            break
        if gap < progress_gap - MOTION_MM:
            progress_gap, progress_tick = gap, t
        elif t - progress_tick > proc.stall_ticks:
            tick.reopen(open_pos)
            raise RuntimeError(
                f"the jaw stopped closing at gap {gap:.1f} mm (no progress for "
                f"{proc.stall_ticks} ticks at {speed_mm_s} mm/s, stop_gap_mm="
                f"{proc.stop_gap_mm}); it was opened again. Is something between the jaws, "
                "or stop_gap_mm below the gap at which the faces touch?"
            )
        if gap > start_gap - MOTION_MM:
            onset = [*onset[-(ONSET_LEAD - 1) :], obs[tm.EFFORT]]
            continue  # not moving yet (the controller's warm-up at rest)
        if moving_ticks < ONSET_TICKS:
            onset.append(obs[tm.EFFORT])
        moving_ticks += 1
        if moving_ticks > proc.skip_ticks:
            moving.append(obs[tm.EFFORT])
    else:
        tick.reopen(open_pos)
        raise RuntimeError(
            f"the jaw did not reach stop_gap_mm={proc.stop_gap_mm} within max_ticks="
            f"{proc.max_ticks} at {speed_mm_s} mm/s (gap {obs[tm.GAP_MM]:.1f} mm); is the "
            "gripper blocked or stop_gap_mm below its closed gap?"
        )
    end_gap = float(obs[tm.GAP_MM])
    tick.reopen(open_pos)
    if len(moving) < 10:
        raise RuntimeError(
            f"only {len(moving)} moving samples at {speed_mm_s} mm/s between gaps "
            f"{start_gap:.1f} and {end_gap:.1f} mm: open wider (open_request) or lower "
            "stop_gap_mm"
        )
    closing = Closing(speed_mm_s, np.asarray(rest), np.asarray(moving), start_gap, end_gap)
    closing.onset = np.asarray(onset) if len(onset) == ONSET_LEAD + ONSET_TICKS else np.zeros(0)
    return closing


def pose_rests(robot, proc: NoiseProcedure, open_pos: float) -> list[np.ndarray]:
    """The rest samples at each extra pose (the jaw open), then back to the starting pose."""
    if not proc.poses:
        return []
    tick = Ticker(robot, proc.pace)
    tick.ramp_gripper(open_pos, proc.open_units_per_tick)
    start = dict(tick.arm)
    n_rest = int(robot.config.control.detector.n_warm)
    groups = []
    for pose in proc.poses:
        tick.ramp_arm({j: start[j] + pose.get(j, 0.0) for j in start}, proc.pose_ticks, open_pos)
        groups.append(np.asarray(_rest(tick, open_pos, proc.open_ticks, n_rest)))
    tick.ramp_arm(start, proc.pose_ticks, open_pos)
    return groups


def _center(x: np.ndarray, baseline: str) -> float:
    return float(np.median(x) if baseline == "median" else np.mean(x))


def measure(make_robot, proc: NoiseProcedure, robot_type: str = "", progress=None) -> NoiseResult:
    """`make_robot(speed_mm_s)` returns a connected robot whose gate runs the probe."""
    per_speed, all_closings, poses, config = [], [], [], None
    for v in proc.speeds_mm_s:
        closings = []
        robot = make_robot(v)
        config = robot.config
        open_pos = open_request(config, proc.open_request)
        for _ in range(proc.n_closings):
            with quiet_probe(), reopened_on_interrupt(robot, open_pos, proc.pace):
                closings.append(free_closing(robot, proc, v, open_pos))
            if progress is not None:
                progress()
        if not poses:
            with quiet_probe():
                poses = pose_rests(robot, proc, open_pos)
        per_speed.append(stats(v, closings))
        all_closings += closings
    sigma = max(s.sigma for s in per_speed)
    if not np.isfinite(sigma) or sigma <= 0:
        raise RuntimeError(
            f"the effort reading did not vary during {proc.n_closings} free closings per speed "
            f"(sigma={sigma!r}): is gripper.effort the servo's Present_Load? A constant reading "
            "cannot set a threshold"
        )
    det = config.control.detector
    rest_groups = [c.rest for c in all_closings if c.rest.size] + [g for g in poses if g.size]
    rest_all = np.concatenate(rest_groups)
    rest_level = float(rest_all.mean())
    sigma_rest = _pooled_std(rest_groups)
    sigma_rest = sigma_rest if np.isfinite(sigma_rest) else 0.0
    centers = [_center(g, det.baseline) for g in rest_groups]
    spread = max(abs(c - rest_level) for c in centers)
    everything = np.concatenate([rest_all, *[c.moving for c in all_closings]])
    quantum = 1.0 if np.all(everything == np.round(everything)) else 0.0
    se = BASELINE_SE_FACTOR[det.baseline] * sigma_rest / math.sqrt(det.n_warm)
    allowance = spread + max(Z_REST * se, quantum, 1e-6 * max(1.0, abs(rest_level)))
    offsets = np.asarray([o for s in per_speed for o in s.offsets])
    off_mean = float(offsets.mean())
    off_se = float(offsets.std(ddof=1) / math.sqrt(offsets.size)) if offsets.size > 1 else 0.0
    clear = abs(off_mean) >= max(3.0 * off_se, 3.0 * sigma / math.sqrt(SIGN_CHECK_TICKS))
    result = NoiseResult(
        speeds=per_speed,
        sigma=sigma,
        threshold=0.0,
        n_sigma=proc.n_sigma,
        robot_type=robot_type or str(getattr(config, "type", "")),
        measured_at=time.strftime("%Y-%m-%dT%H:%M:%S"),
        sigma_rest=sigma_rest,
        rest_level=rest_level,
        rest_spread=spread,
        rest_allowance=allowance,
        rest_groups=centers,
        offset_mean=off_mean,
        offset_se=off_se,
        sign_observed=int(np.sign(off_mean)) if clear else 0,
        robot_sign=robot_sign(config),
        quantum=quantum,
        units=effort_units(config),
        n_warm=int(det.n_warm),
        n_persist=int(det.n_persist),
    )
    result.rho, result.rho_upper = nm.ar1_upper([c.moving for c in all_closings])
    result.session_drift_sigmas = nm.session_drift_sigmas(centers, rest_level, se, sigma)
    result.delay_ticks = nm.effort_delay_ticks(
        [c.onset for c in all_closings], ONSET_LEAD, off_mean, sigma
    )
    result.n_samples = int(min(s.n_samples for s in per_speed))
    result.threshold = result.values(result.sign_observed or 1)["control.detector.threshold"]
    return result
