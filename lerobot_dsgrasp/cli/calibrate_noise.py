"""`dsgrasp-calibrate-noise`: measure the gripper's free-closing effort, write the calibration.

    dsgrasp-calibrate-noise --robot.type=so101_dsgrasp --robot.port=/dev/ttyACM0 \\
        --robot.id=my_follower --procedure.speeds_mm_s='[0.25, 4, 10]'
    dsgrasp-calibrate-noise --config_path=configs/trial/noise_sim.yaml  # the simulated arm

Nothing may be between the jaws on the real arm (the simulated one always holds a cube:
stop_gap_mm keeps the closing above it). Prints sigma, the rest level and its allowance, the
free-closing offset and the effort sign it implies, the threshold, and the certified floor of
the calibrated configuration at each speed; writes (or updates) the effort calibration file
(--output, default outputs/calibration/<robot type>[_<id>].yaml) that the robot config names
with `--robot.effort_calibration=<file>`.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field

from lerobot.robots.config import RobotConfig

import lerobot_dsgrasp.robots  # noqa: F401  (registers the robot types)
from lerobot_dsgrasp.hardware.noise_calibration import NoiseProcedure
from lerobot_dsgrasp.hardware.probe import probe_robot_config

__all__ = ["CalibrateNoiseConfig", "main", "parse_args", "probe_robot_config", "report_lines"]
PROG = "dsgrasp-calibrate-noise"


@dataclass
class CalibrateNoiseConfig:
    robot: RobotConfig
    procedure: NoiseProcedure = field(default_factory=NoiseProcedure)
    # The calibration file to write or update; None: the file robot.effort_calibration names,
    # else outputs/calibration/<robot type>[_<id>].yaml.
    output: str | None = None


def parse_args(argv: Sequence[str] | None = None) -> CalibrateNoiseConfig:
    from lerobot_dsgrasp.cli.parsing import parse_config

    return parse_config(CalibrateNoiseConfig, argv, PROG)


def report_lines(result, control, speeds, values: dict | None = None) -> list[str]:
    """The measurement per speed, what it implies, and the floor of the calibrated config."""
    from lerobot_dsgrasp.hardware import calibration_file as cf
    from lerobot_dsgrasp.hardware.floor_report import describe, floor_table, speeds_for_epsilon

    if values is None:
        values = result.values(result.sign_observed or 1)
    lines = [
        f"{'speed mm/s':>10} {'closings':>8} {'samples':>8} {'sigma':>8} {'sigma rest':>10} "
        f"{'rest':>8} {'offset':>8}"
    ]
    for s in result.speeds:
        lines.append(
            f"{s.speed_mm_s:>10g} {s.n_closings:>8} {s.n_samples:>8} {s.sigma:>8.4g} "
            f"{s.sigma_rest:>10.4g} {s.baseline:>8.4g} {s.offset:>8.3g}"
        )
    det = {k.rsplit(".", 1)[1]: v for k, v in values.items()}
    sign = {1: "positive", -1: "negative", 0: "not determined (within noise)"}
    lines += [
        f"\nnoise_sigma = {det['noise_sigma']:g} {result.units} (the largest over the speeds)",
        f"rest level {result.rest_level:.4g} over {len(result.rest_groups)} rest groups "
        f"(closings and poses); rest_allowance = R {result.rest_spread:.3g} + 4.89 x the "
        f"baseline's standard error = {det['rest_allowance']:g}",
        f"free-closing offset {result.offset_mean:+.3g} +- {result.offset_se:.2g} (moving minus "
        f"rest, as read): {sign[result.sign_observed]}",
    ]
    if result.sign_observed < 0:
        lines.append(
            "  free closing loads the motor the way a squeeze does, so this servo reports "
            "squeezing as negative: the file flips effort_sign and stores the levels flipped"
        )
    lines.append(
        f"detector.threshold = max(offset, 0) + {result.n_sigma:g} sigma = "
        f"{det['threshold']:g} (free_closing_offset {det['free_closing_offset']:g}, "
        f"effort_quantum {det['effort_quantum']:g})\n"
    )
    calibrated = cf.apply(control, values)
    threshold = calibrated.detector.threshold
    rows = floor_table(calibrated, threshold, speeds)
    found = speeds_for_epsilon(calibrated, threshold, max(20.0, *speeds))
    lines += describe(rows, calibrated, found)
    lines.append(
        f"(alpha {calibrated.alpha:.4g} is the robot config's: dsgrasp-calibrate-alpha measures "
        "a lower bound for it)"
    )
    return lines


def install_tqdm_output():
    """Warnings and log records go through tqdm.write (never into a progress bar)."""
    import contextlib
    import warnings

    from tqdm import tqdm
    from tqdm.contrib.logging import logging_redirect_tqdm

    stack = contextlib.ExitStack()
    stack.enter_context(warnings.catch_warnings())
    warnings.showwarning = lambda msg, cat, *a, **k: tqdm.write(
        f"{cat.__name__}: {msg}", file=sys.stderr
    )
    stack.enter_context(logging_redirect_tqdm())
    return stack


# Task fields a hint repeats when this run set them: they decide whether the robot's floor
# check passes with the calibrated sensor.
TASK_FIELDS = (
    "epsilon_pct",
    "diameter_mm",
    "min_diameter_mm",
    "k_min_n_per_m",
    "v_close_mm_s",
    "v_persist_mm_s",
    "close_during_warmup",
)


def hint(base, path) -> tuple[str, str | None]:
    """The flags that run a robot on the calibration (the robot's own, the task fields this
    run set away from the robot type's defaults, and the file), and None if they build a
    robot config, else why not."""
    from lerobot_dsgrasp.hardware.probe import robot_flags

    flags = robot_flags(base).split()
    plain = next(f for f in dataclasses.fields(base) if f.name == "control").default_factory()
    for name in TASK_FIELDS:
        value = getattr(base.control, name)
        if value != getattr(plain, name):
            text = "null" if value is None else str(value).lower()
            flags.append(f"--robot.control.{name}={text}")
    flags.append(f"--robot.effort_calibration={path}")
    try:
        parse_args(flags)
    except ValueError as e:
        return " ".join(flags), str(e)
    return " ".join(flags), None


def main(argv: Sequence[str] | None = None) -> int:
    from tqdm import tqdm

    from lerobot_dsgrasp.hardware import calibration_file as cf
    from lerobot_dsgrasp.hardware.noise_calibration import measure, write_calibration
    from lerobot_dsgrasp.hardware.probe import connect_probe

    try:
        cfg = parse_args(argv)
    except ValueError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    base = cfg.robot
    proc = cfg.procedure
    current = {"robot": None, "n": 0}

    def make_robot(speed_mm_s: float):
        if current["robot"] is not None:
            current["robot"].disconnect()
        current["robot"] = connect_probe(base, speed_mm_s, current["n"])
        current["n"] += 1
        return current["robot"]

    total = proc.n_closings * len(proc.speeds_mm_s)
    with install_tqdm_output():
        bar = tqdm(total=total, desc="free closings", unit="closing")
        try:
            result = measure(make_robot, proc, robot_type=base.type, progress=lambda: bar.update())
        except RuntimeError as err:
            bar.close()
            print(f"{PROG}: error: {err}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            bar.close()
            print(f"{PROG}: interrupted, nothing written", file=sys.stderr)
            return 130
        finally:
            bar.close()
            if current["robot"] is not None and current["robot"].is_connected:
                current["robot"].disconnect()
    out = cf.output_path(cfg.output, base)
    try:
        notes = write_calibration(out, result, base.control.detector)
    except ValueError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    values = cf.flatten(cf.read(out)["robot"])
    control_values = {k: v for k, v in values.items() if k.startswith("control.")}
    print("\n".join(report_lines(result, base.control, proc.speeds_mm_s, control_values)))
    for note in notes:
        print(note)
    flags, problem = hint(base, out)
    print(f"\nwrote {out} (the measurement: {out.with_suffix('.noise.json').name})")
    print(f"use it: {flags}")
    if problem:
        print(f"  note: the robot refuses these settings: {problem}")
    print(
        f"next, alpha on a reference: dsgrasp-calibrate-alpha {flags} "
        "--reference.k_n_per_m=<rate> --reference.rel_uncertainty=<fraction> "
        "--reference.size_mm=<mm> --procedure.open_request=<a few mm wider>"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
