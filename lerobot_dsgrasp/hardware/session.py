"""A session of the hardware protocol: every (method, object, seed) trial not yet in the CSV.

Every finished trial is appended to a CSV at once; a rerun skips the (method, object, seed)
trials already in it, so an interrupted session loses at most the trial in progress.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from .protocol import GRIPPER_POS, Method, Operator, ProtocolConfig, TrialAborted
from .records import TrialRecord, append_record, done_keys, read_records
from .runner import TrialRunner


@dataclass
class SessionOutcome:
    ran: list[TrialRecord]
    skipped: int  # already in the CSV
    interrupted: bool
    rows: list[dict]  # every row of the CSV at the end


def cell_robot_config(
    base,
    method: Method,
    label: str,
    seed: int,
    object_overrides: dict[str, dict],
    allow_below_floor: bool = True,
):
    """The robot config of one trial: the method's controller and epsilon, the object's
    overrides (simulation: object_k_n_per_m, ...), and the seed where the robot has one."""
    control = dataclasses.replace(
        base.control, method="strain", allow_below_floor=allow_below_floor
    )
    if method.epsilon_pct is not None:
        control = dataclasses.replace(control, epsilon_pct=method.epsilon_pct)
    changes = {
        "controller": method.controller,
        "control": control,
        "telemetry_in_state": True,
        **object_overrides.get(label, {}),
    }
    names = {f.name for f in dataclasses.fields(base)}
    unknown = sorted(set(changes) - names)
    if unknown:
        raise ValueError(
            f"object_overrides[{label!r}] sets {unknown}, which {type(base).__name__} does not "
            f"have; accepted: {', '.join(sorted(names))}"
        )
    if "seed" in names:
        changes["seed"] = seed
    if "disable_torque_on_disconnect" in names:
        # The session reconnects between cells (a new controller); a limp arm would drop.
        changes["disable_torque_on_disconnect"] = False
    return dataclasses.replace(base, **changes)


def run_session(
    cfg: ProtocolConfig,
    csv_path: Path,
    make_robot: Callable[[Method, str, int], object],
    operator: Operator,
    recorder=None,
    say: Callable[[str], None] = print,
) -> SessionOutcome:
    """Every (method, object, seed) trial not yet in the CSV, in protocol order.

    `make_robot(method, label, seed)` returns a connected robot, reused while it returns the
    same object; `recorder` (optional) gets `start(robot)`, `frame(obs, action)`, `save() -> int`,
    `discard()`. Ctrl-C or an operator 'q' stops after opening the gripper; the trial in
    progress is not recorded.
    """
    from tqdm import tqdm

    rows = read_records(csv_path)
    done = done_keys(rows)
    todo = [k for k in cfg.trial_keys() if k not in done]
    methods = {m.label: m for m in cfg.parsed_methods}
    ran: list[TrialRecord] = []
    interrupted = False
    robot = None
    bar = tqdm(total=len(todo), desc="trials", unit="trial")
    try:
        for m_label, label, seed in todo:
            method = methods[m_label]
            robot = make_robot(method, label, seed)
            record = None
            if recorder is not None:
                recorder.start(robot)
                record = recorder.frame
            runner = TrialRunner(robot, cfg, operator, record)
            try:
                rec = runner.run(method, label, seed)
            except BaseException:
                if recorder is not None:
                    recorder.discard()
                _open_gripper(runner)
                raise
            if recorder is not None:
                rec.episode_index = recorder.save()
            append_record(csv_path, rec)
            ran.append(rec)
            bar.update(1)
            bar.set_postfix_str(
                f"{m_label}/{label}/{seed}: "
                f"{'ok' if rec.success else 'slip'}, score {rec.damage_score}"
            )
    except (KeyboardInterrupt, TrialAborted) as e:
        interrupted = True
        say(
            f"\nstopped ({type(e).__name__}); {len(ran)} trials done this session, rerun the "
            "same command to resume"
        )
    finally:
        bar.close()
    return SessionOutcome(ran, len(done), interrupted, read_records(csv_path))


def _open_gripper(runner: TrialRunner) -> None:
    # The robot may be what failed; opening is best effort. A gripper fault raises from
    # get_observation, so when a whole tick fails the open goal is sent alone: an open
    # request needs no new sample (it passes through and ends the grasp).
    try:
        runner._tick(None, runner.open_pos)
    except Exception:
        with contextlib.suppress(Exception):
            runner.robot.send_action({GRIPPER_POS: float(runner.open_pos)})
