"""The guard's cues beyond the effort reading (docs/method.md section 3): a contact the
reading hides, on a position servo with the real robot's defaults, and a declared size with
a tolerance, on the analytic plant.

    python -m lerobot_dsgrasp.cli.guard_cues                 # outputs/guard_cues/, minutes
    python -m lerobot_dsgrasp.cli.guard_cues --closes=20     # a quick look
    python -m lerobot_dsgrasp.cli.guard_cues --hidden=false --closes=20000 --offsets_mm='[-0.5]'

Hidden contact: the closes of `hidden_rows`, each on sim/servo_plant.py (an STS3215-like
servo) at k_min, D = 35 mm declared with the robot's 1 mm tolerance, epsilon at the floor,
with the effort reading live, saturated at 0.3 N, or reading 0 every 3rd tick; the
servo-tracking cue on (the robot's default) and off. Size: fixed-D closes of objects up to
1.5 mm off their declared 35 mm, exact and with a 1 mm tolerance.
"""

from __future__ import annotations

import collections
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from lerobot_dsgrasp.control import ControllerConfig, FaultCode
from lerobot_dsgrasp.control.tracking import TrackingConfig
from lerobot_dsgrasp.gripper.config import hardware_control_defaults
from lerobot_dsgrasp.sim.plant import HookeanPlant
from lerobot_dsgrasp.sim.servo_plant import ServoPlant

DRIVE_OFFSET = 14.0  # load units while closing free (the public SO-ARM100 logs)
D_MM = 35.0


def hardware(**kw) -> ControllerConfig:
    """The real robot's defaults with a calibrated drive offset (threshold 3.3 sigma above
    it, as dsgrasp-calibrate-noise writes), D = 35 mm, epsilon at the certified floor."""
    c = hardware_control_defaults()
    det = dataclasses.replace(
        c.detector, free_closing_offset=DRIVE_OFFSET, threshold=DRIVE_OFFSET + 3.3 * 4.0
    )
    c = dataclasses.replace(c, diameter_mm=D_MM, goal_resolution_mm=0.115, detector=det, **kw)
    return dataclasses.replace(c, epsilon_pct=round(c.build().floor * 100 + 0.005, 3))


def saturated(t: int, effort: float, plant: ServoPlant, c: ControllerConfig) -> float:
    """The reading's force saturates at 0.3 N, noise on top (it does not freeze)."""
    top = plant.rest_level + DRIVE_OFFSET + 0.3 * c.alpha
    return round(min(plant.rest_level + plant.duty, top) + plant.rng.normal(0.0, plant.sigma))


def zero_every_third(t: int, effort: float, plant, c) -> float:
    """Reads 0 every 3rd tick after the warm-up: no persistence run ever completes."""
    return 0.0 if t > c.detector.n_warm + 2 and t % 3 == 2 else effort


def live(t: int, effort: float, plant, c) -> float:
    return effort


STREAMS = {"live": live, "saturated at 0.3 N": saturated, "0 every 3rd tick": zero_every_third}


def servo_close(c, stream, *, k=2000.0, seed=0, free_mm=6.0, ticks=2500, **plant_kw):
    """One close on the servo plant; (controller, peak true strain)."""
    d = c.diameter_mm * 1e-3
    rng = np.random.default_rng([seed, 1])
    plant = ServoPlant(
        k=k, diameter_m=d, gap0_m=d + free_mm * 1e-3 + rng.random() * 0.1e-3, seed=seed,
        tick_m=c.goal_resolution_mm * 1e-3, **plant_kw,
    )  # fmt: skip
    ctrl, peak = c.build(), 0.0
    for t in range(ticks):
        gap, effort = plant.read()
        plant.advance(ctrl.step(gap, stream(t, effort, plant, c)))
        peak = max(peak, plant.true_strain)
        if ctrl.state.aborted and plant.force == 0.0:
            break
    return ctrl, peak


def size_close(cfg: ControllerConfig, d_true: float, seed: int, k=2000.0, ticks=600):
    """One fixed-D close of an object of size d_true on the analytic plant (the paper's
    sensor); (state, peak true strain)."""
    rng = np.random.default_rng([seed, 5])
    v = cfg.v_close_mm_s * 1e-3 * cfg.control_period_s
    top = (cfg.diameter_mm + cfg.diameter_tolerance_mm) * 1e-3
    gap0 = max(d_true, top) + 14 * v + rng.random() * v
    plant = HookeanPlant(k=k, diameter_m=d_true, alpha=0.025, sigma=0.003, gap0_m=gap0, seed=seed)
    ctrl, peak = cfg.build(), 0.0
    for _ in range(ticks):
        gap, effort = plant.read()
        plant.advance(ctrl.step(gap, effort))
        peak = max(peak, plant.true_strain)
    return ctrl.state, peak


# (label, plant keywords, the config's tracking block or None for the robot's default)
SLOW = {"damping_n_s_per_m": 100.0, "stiction": 1.5}
PLANTS = [
    ("STS3215-like (P 16, drag 40 N s/m, stiction 1.3)", {}, None),
    ("slow drive: drag 100 N s/m (lag 0.1 s), stiction 1.5", SLOW, None),
    ("the same, lag_s declared 0.1 s", SLOW, TrackingConfig(gain_per_tick=4.0, lag_s=0.1)),
    ("a stiffer loop than declared: P 32 (8 units a tick)", {"gain_per_tick": 8.0}, None),
    ("the default plant, cue off", {}, TrackingConfig()),
]


def _code(state) -> str:
    if state.fault_code != FaultCode.NONE:
        return FaultCode(state.fault_code).name
    return "grasped" if state.committed else "open"


@dataclass
class GuardCuesConfig:
    output_dir: str = "outputs/guard_cues"
    closes: int = 300  # per row
    offsets_mm: list[float] = field(default_factory=lambda: [-1.5, -1.0, -0.5, 0.5, 1.0, 1.5])
    hidden: bool = True  # false: the size rows only (what a 20 000-close size run wants)

    def __post_init__(self) -> None:
        if not (isinstance(self.closes, int) and self.closes >= 1):
            raise ValueError(f"closes={self.closes!r} is invalid: expected an int >= 1")


def hidden_rows(cfg: GuardCuesConfig) -> list[str]:
    rows = ["| plant | reading | closes | above epsilon + 0.5 % | worst, over epsilon | ends |",
            "|---|---|---|---|---|---|"]  # fmt: skip
    for label, plant_kw, tracking in PLANTS:
        c = hardware() if tracking is None else hardware(tracking=tracking)
        eps = c.epsilon_pct / 100
        for name, stream in STREAMS.items():
            codes, peaks = collections.Counter(), []
            for seed in tqdm(range(cfg.closes), desc=f"{label[:24]} / {name}", leave=False):
                ctrl, peak = servo_close(c, stream, seed=seed, **plant_kw)
                codes[_code(ctrl.state)] += 1
                peaks.append(peak)
            over = sum(p > eps + 0.005 for p in peaks)
            ends = ", ".join(f"{k} {n}" for k, n in sorted(codes.items()))
            rows.append(
                f"| {label} | {name} | {cfg.closes} | {over} | "
                f"{(max(peaks) - eps) * 100:+.2f} % | {ends} |"
            )
    return rows


def size_rows(cfg: GuardCuesConfig) -> list[str]:
    rows = [
        "| tolerance | object vs declared | closes | ends | peak max |",
        "|---|---|---|---|---|",
    ]
    for tol in (0.0, 1.0):
        c = ControllerConfig(epsilon_pct=1.45, diameter_mm=D_MM, diameter_tolerance_mm=tol)
        for off in cfg.offsets_mm:
            codes, peak = collections.Counter(), 0.0
            for seed in tqdm(range(cfg.closes), desc=f"tolerance {tol} / {off:+}", leave=False):
                s, p = size_close(c, (D_MM + off) * 1e-3, seed)
                codes[_code(s)] += 1
                peak = max(peak, p)
            ends = ", ".join(f"{k} {n}" for k, n in sorted(codes.items()))
            rows.append(
                f"| {tol:g} mm | {off:+g} mm | {cfg.closes} | {ends} | {peak * 100:.3f} % |"
            )
    return rows


def run(cfg: GuardCuesConfig) -> Path:
    c = hardware()
    hidden = hidden_rows(cfg) if cfg.hidden else ["(not run: --hidden=false)"]
    sizes = size_rows(cfg)
    text = "\n".join(
        [
            "# The guard's cues beyond the effort reading",
            "",
            f"Hidden contact at k_min = 2000 N/m, D = {D_MM:g} mm (tolerance "
            f"{c.diameter_tolerance_mm:g} mm), epsilon = the floor {c.epsilon_pct:.3f} %, the "
            f"net {c.net_tolerance_m * 1e3:.2f} mm past D (1 - epsilon):",
            "",
            *hidden,
            "",
            "Fixed-D closes at epsilon 1.45 %, D = 35 mm declared, the paper's sensor, k = k_min:",
            "",
            *sizes,
            "",
        ]
    )
    out = Path(cfg.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "guard_cues.md"
    path.write_text(text)
    return path
