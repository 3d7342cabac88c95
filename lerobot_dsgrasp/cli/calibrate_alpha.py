"""`dsgrasp-calibrate-alpha`: alpha's lower bound from a squeeze on a reference of known k.

    dsgrasp-calibrate-alpha --robot.type=so101_dsgrasp --robot.port=/dev/ttyACM0 \\
        --robot.id=my_follower \\
        --robot.effort_calibration=outputs/calibration/so101_dsgrasp_my_follower.yaml \\
        --reference.k_n_per_m=1000 --reference.rel_uncertainty=0.1 --reference.size_mm=20 \\
        --procedure.open_request=20
    dsgrasp-calibrate-alpha --config_path=configs/trial/alpha_sim.yaml  # the simulated arm

Put the reference (a compression spring of stated rate, or a block measured with a kitchen
scale and a ruler, docs/hardware.md step 3) between the jaws, squeeze axis along its axis.
The tool closes on it slowly, fits load against gap past the contact, and writes the
conservative alpha and the observed effort sign into the calibration file (--output, default
the file robot.effort_calibration names, else outputs/calibration/<robot type>[_<id>].yaml),
keeping whatever dsgrasp-calibrate-noise wrote there.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass, field

from lerobot.robots.config import RobotConfig

import lerobot_dsgrasp.robots  # noqa: F401  (registers the robot types)
from lerobot_dsgrasp.hardware.alpha_calibration import AlphaProcedure, Reference

PROG = "dsgrasp-calibrate-alpha"


@dataclass
class CalibrateAlphaConfig:
    robot: RobotConfig
    reference: Reference = field(default_factory=Reference)
    procedure: AlphaProcedure = field(default_factory=AlphaProcedure)
    # The calibration file to update; None: the file robot.effort_calibration names, else
    # outputs/calibration/<robot type>[_<id>].yaml.
    output: str | None = None


def parse_args(argv: Sequence[str] | None = None) -> CalibrateAlphaConfig:
    from lerobot_dsgrasp.cli.parsing import parse_config

    cfg = parse_config(CalibrateAlphaConfig, argv, PROG)
    cfg.reference.require_stated()
    return cfg


def floor_lines(base, path) -> list[str]:
    """The certified floor with the calibrated file applied, at the robot's own closing speed
    and the speeds the noise was measured at."""
    from lerobot_dsgrasp.hardware import calibration_file as cf
    from lerobot_dsgrasp.hardware.floor_report import describe, floor_table, speeds_for_epsilon

    data = cf.read(path)
    values = {k: v for k, v in cf.flatten(data["robot"]).items() if k.startswith("control.")}
    control = cf.apply(base.control, values)
    th = control.detector.threshold
    noise = (data.get("measured") or {}).get("noise") or {}
    speeds = sorted({float(control.v_close_mm_s), *noise.get("speeds_mm_s", [])})
    rows = floor_table(control, th, speeds)
    return describe(rows, control, speeds_for_epsilon(control, th))


def main(argv: Sequence[str] | None = None) -> int:
    from tqdm import tqdm

    from lerobot_dsgrasp.cli.calibrate_noise import hint, install_tqdm_output
    from lerobot_dsgrasp.hardware import calibration_file as cf
    from lerobot_dsgrasp.hardware.alpha_calibration import measure
    from lerobot_dsgrasp.hardware.alpha_record import summary, write_alpha
    from lerobot_dsgrasp.hardware.probe import connect_probe

    try:
        cfg = parse_args(argv)
    except ValueError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    base, proc = cfg.robot, cfg.procedure
    out = cf.output_path(cfg.output, base)
    robot = None
    with install_tqdm_output():
        bar = tqdm(total=proc.n_closings, desc="squeezes on the reference", unit="closing")
        try:
            robot = connect_probe(base, proc.speed_mm_s)
            result = measure(robot, cfg.reference, proc, progress=lambda: bar.update())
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
            if robot is not None and robot.is_connected:
                robot.disconnect()
    try:
        notes = write_alpha(out, result)
    except ValueError as err:
        print(f"{PROG}: error: {err}", file=sys.stderr)
        return 2
    print("\n".join(summary(result)))
    for note in notes:
        print(note)
    print()
    print("\n".join(floor_lines(base, out)))
    print(
        f"\nwrote control.alpha and effort_sign into {out} (closings: "
        f"{out.with_suffix('.alpha.json').name})"
    )
    flags, problem = hint(base, out)
    print(f"use it: {flags}")
    if problem:
        print(f"  note: the robot refuses these settings: {problem}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
