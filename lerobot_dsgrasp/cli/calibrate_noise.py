"""`dsgrasp-calibrate-noise`: measure the gripper's free-closing effort noise, set the threshold.

    dsgrasp-calibrate-noise --robot.type=so101_dsgrasp --robot.port=/dev/ttyACM0 \\
        --robot.id=my_follower --procedure.speeds_mm_s='[2, 5, 10]'
    dsgrasp-calibrate-noise --config_path=configs/trial/noise_sim.yaml  # the simulated arm

Nothing may be between the jaws on the real arm (the simulated one always holds a cube:
stop_gap_mm keeps the closing above it). Prints sigma, dI_th = 3.3 sigma and the detection
floor at each speed for the robot's k_min / k_max and D, and writes --output (YAML shaped like
the robot config: `--config_path=<output>` or paste its `robot.control.detector` block).
"""

from __future__ import annotations

import dataclasses
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from lerobot.robots.config import RobotConfig

import lerobot_dsgrasp.robots  # noqa: F401  (registers the robot types)
from lerobot_dsgrasp.hardware.noise_calibration import NoiseProcedure


@dataclass
class CalibrateNoiseConfig:
    robot: RobotConfig
    procedure: NoiseProcedure = field(default_factory=NoiseProcedure)
    output: str = "dsgrasp_noise.yaml"


def parse_args(argv: Sequence[str] | None = None) -> CalibrateNoiseConfig:
    from lerobot_dsgrasp.cli.parsing import parse_config

    return parse_config(CalibrateNoiseConfig, argv, "dsgrasp-calibrate-noise")


def probe_robot_config(base: RobotConfig, speed_mm_s: float) -> RobotConfig:
    """The robot config of the closings at one speed (a reconnect per speed)."""
    from lerobot_dsgrasp.hardware.noise_calibration import probe_control

    changes = {}
    if hasattr(base, "disable_torque_on_disconnect"):
        # Reconnecting for the next speed must not leave the arm limp in between.
        changes["disable_torque_on_disconnect"] = False
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the probe's detector is below any floor on purpose
        return dataclasses.replace(
            base,
            controller="strain",
            telemetry_in_state=True,
            control=probe_control(base.control, speed_mm_s),
            **changes,
        )


def report_lines(result, control, speeds) -> list[str]:
    from lerobot_dsgrasp.hardware.noise_calibration import floor_table, speed_for_epsilon

    lines = [
        f"{'speed mm/s':>10} {'closings':>8} {'samples':>8} {'sigma':>10} "
        f"{'sigma rest':>10} {'baseline':>10} {'offset':>10}"
    ]
    for s in result.speeds:
        lines.append(
            f"{s.speed_mm_s:>10g} {s.n_closings:>8} {s.n_samples:>8} {s.sigma:>10.4g} "
            f"{s.sigma_rest:>10.4g} {s.baseline:>10.4g} {s.offset:>10.3g}"
        )
    lines.append(
        f"\nrecommended detector.threshold = {result.n_sigma:g} sigma = "
        f"{result.threshold:.4g} effort units (sigma {result.sigma:.4g}, the largest "
        "over the speeds)"
    )
    worst = max(result.speeds, key=lambda s: abs(s.offset))
    if not control.close_during_warmup and abs(worst.offset) > 0.3 * result.threshold:
        lines.append(
            f"warning: while moving the effort sits {worst.offset:.3g} from its rest level "
            f"(at {worst.speed_mm_s:g} mm/s). With the baseline at rest "
            f"(close_during_warmup=false) the detector reads that as force: use a threshold of "
            f"at least |offset| + {result.n_sigma:g} sigma = "
            f"{abs(worst.offset) + result.threshold:.4g}, or close_during_warmup=true"
        )
    d = control.diameter_mm if control.diameter_mm != "auto" else control.min_diameter_mm
    lines.append(
        f"\ndetection floor (paper 6.3) with this threshold, alpha={control.alpha:.4g}, "
        f"D={d:g} mm, N_persist={control.detector.n_persist}:"
    )
    lines.append(
        f"{'speed mm/s':>10} {'at k_min':>10} {'at k_max':>10}  epsilon {control.epsilon_pct:g} %"
    )
    for row in floor_table(control, result.threshold, speeds):
        lines.append(
            f"{row.speed_mm_s:>10g} {row.floor_k_min_pct:>9.3g}% "
            f"{row.floor_k_max_pct:>9.3g}%  "
            f"{'certified' if row.epsilon_ok else 'BELOW THE FLOOR'}"
        )
    v = speed_for_epsilon(control, result.threshold)
    lines.append(
        f"k_min={control.k_min_n_per_m:g} N/m (softest), k_max={control.k_max_n_per_m:g} N/m "
        "(stiffest); the certified floor binds at k_min (docs/method.md). "
        + (
            f"Fastest closing speed certifying epsilon={control.epsilon_pct:g} %: {v:.3g} mm/s."
            if v is not None
            else f"No closing speed certifies epsilon={control.epsilon_pct:g} %: the threshold "
            "term alone is above it."
        )
    )
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    from lerobot.robots.utils import make_robot_from_config
    from tqdm import tqdm

    from lerobot_dsgrasp.hardware.noise_calibration import measure, write_calibration

    try:
        cfg = parse_args(argv)
    except ValueError as err:
        print(f"dsgrasp-calibrate-noise: error: {err}", file=sys.stderr)
        return 2
    base = cfg.robot
    proc = cfg.procedure
    current = {"robot": None}

    def make_robot(speed_mm_s: float):
        if current["robot"] is not None:
            current["robot"].disconnect()
        robot = make_robot_from_config(probe_robot_config(base, speed_mm_s))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            robot.connect()
        current["robot"] = robot
        return robot

    total = proc.n_closings * len(proc.speeds_mm_s)
    bar = tqdm(total=total, desc="free closings", unit="closing")
    try:
        result = measure(make_robot, proc, robot_type=base.type, progress=lambda: bar.update(1))
    except RuntimeError as err:
        print(f"dsgrasp-calibrate-noise: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("dsgrasp-calibrate-noise: interrupted, nothing written", file=sys.stderr)
        return 130
    finally:
        bar.close()
        if current["robot"] is not None and current["robot"].is_connected:
            current["robot"].disconnect()
    print("\n".join(report_lines(result, base.control, proc.speeds_mm_s)))
    out = Path(cfg.output).expanduser()
    write_calibration(out, result, base.control.detector)
    print(
        f"\nwrote {out} (and {out.with_suffix('.json').name}); use it with "
        f"--config_path={out} --robot.type={base.type} ..., or "
        f"--robot.control.detector.threshold={result.threshold:.6g}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
