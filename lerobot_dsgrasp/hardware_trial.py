"""The paper's hardware protocol (section 4.2) on any dsgrasp robot, real or simulated.

Per trial: the gripper opens, the operator places the object, the arm rests while the
controller takes its baseline from N_warm = 10 effort samples, the jaw closes (timeout after
500 closing ticks without a commit), holds 20 ticks, the arm lifts along a joint trajectory
and holds at the top. Success: the minimum force proxy over the top hold, in effort units,
exceeds the slip floor (10 load units). Then the gripper opens, the arm returns, and the
operator scores the damage on the paper's 4-point visual scale (0 none ... 3 crushed).

On so101_dsgrasp_sim the score comes from the simulated ground truth instead (see
`damage_score_from_strain`): score >= 1 is exactly the simulation's damage rule.

Every finished trial is appended to a CSV at once; a rerun skips the (method, object, seed)
trials already in it, so an interrupted session loses at most the trial in progress.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from lerobot_dsgrasp.control import Phase
from lerobot_dsgrasp.control.validation import (
    require_in_range,
    require_int_at_least,
    require_non_negative,
    require_positive,
)
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.sim.metrics import DAMAGE_STRAIN, DAMAGE_TICKS, longest_run_above

ARM = tm.MOTORS[:-1]
GRIPPER_POS = "gripper.pos"
CONTROLLERS = ("strain", "fixed_low", "fixed_high")
PAPER_METHODS = ["strain@0.7", "strain@1.3", "strain@2.0", "fixed_low", "fixed_high"]
SCORE_HELP = "0 = no visible damage, 1 = slight marks, 2 = clear dent, 3 = crushed"


class TrialAborted(Exception):
    """The operator stopped the session (the trial in progress is not recorded)."""


@dataclass(frozen=True)
class Method:
    """One entry of the methods list: `strain@<epsilon %>`, `fixed_low` or `fixed_high`."""

    label: str
    controller: str
    epsilon_pct: float | None  # None: the robot config's (the baselines ignore it)

    @classmethod
    def parse(cls, text: str) -> Method:
        name, _, eps = str(text).strip().partition("@")
        if name not in CONTROLLERS or (name == "strain") != bool(eps):
            raise ValueError(
                f"methods entry {text!r} is invalid: expected strain@<epsilon %> (e.g. "
                f"strain@0.7), fixed_low or fixed_high"
            )
        if not eps:
            return cls(name, name, None)
        label = str(text).strip()
        try:
            value = float(eps)
        except ValueError:
            raise ValueError(
                f"methods entry {text!r} is invalid: {eps!r} is not an epsilon in %"
            ) from None
        require_in_range(f"epsilon of methods entry {text!r}", value, 0.0, 20.0, "%")
        return cls(label, name, value)


@dataclass
class LiftWaypoint:
    """Reach `joints` (degrees) in `ticks` control ticks, linearly; offsets from the pose at
    the start of the trial unless the protocol's lift_relative is false."""

    ticks: int = 75
    joints: dict[str, float] = field(default_factory=lambda: {"shoulder_lift": -10.0})

    def __post_init__(self) -> None:
        require_int_at_least("lift.ticks", self.ticks, 1)
        for name, value in self.joints.items():
            if f"{name}.pos" not in {f"{m}.pos" for m in ARM}:
                raise ValueError(
                    f"lift joint {name!r} is invalid: expected one of {', '.join(ARM)}"
                )
            if not math.isfinite(value):
                raise ValueError(f"lift joint {name}={value!r} is invalid: expected degrees")


@dataclass
class ProtocolConfig:
    """The protocol of paper 4.2; ticks are control ticks of the robot (50 Hz)."""

    methods: list[str] = field(default_factory=lambda: list(PAPER_METHODS))
    objects: list[str] = field(default_factory=lambda: ["soft", "medium", "stiff"])
    seeds: list[int] = field(default_factory=lambda: [0, 1, 2, 3, 4])  # per (method, object)
    open_ticks: int = 25  # gripper open and arm at rest before the close
    hold_ticks: int = 20
    lift: list[LiftWaypoint] = field(default_factory=lambda: [LiftWaypoint()])
    lift_relative: bool = True
    top_hold_ticks: int = 50
    return_ticks: int = 50
    timeout_ticks: int = 500  # closing ticks without a commit
    slip_floor: float = 10.0  # effort units (load units on hardware)
    close_request: float = 0.0  # gripper goal asked for while grasping (the closed end)
    open_request: float | None = None  # None: the robot's open_pos
    # The ground-truth score (simulation): strain thresholds of scores 1, 2 and 3, in percent.
    damage_strain_pct: float = DAMAGE_STRAIN * 100
    score_strain_pct: list[float] = field(default_factory=lambda: [1.5, 3.0, 6.0])
    damage_ticks: int = DAMAGE_TICKS
    # Hold each tick to the robot's control period (real robots); the simulation does not
    # need it.
    pace: bool = True

    def __post_init__(self) -> None:
        self.parsed_methods = [Method.parse(m) for m in self.methods]
        if not self.parsed_methods:
            raise ValueError("methods=[] is invalid: expected at least one method")
        if not self.objects or any(not str(o).strip() for o in self.objects):
            raise ValueError(f"objects={self.objects!r} is invalid: expected non-empty labels")
        if len(set(self.objects)) != len(self.objects):
            raise ValueError(f"objects={self.objects!r} is invalid: labels must be distinct")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"seeds={self.seeds!r} is invalid: expected distinct integers")
        for s in self.seeds:
            require_int_at_least("seeds[]", s, 0)
        for name in (
            "open_ticks",
            "hold_ticks",
            "top_hold_ticks",
            "return_ticks",
            "timeout_ticks",
            "damage_ticks",
        ):
            require_int_at_least(name, getattr(self, name), 1)
        require_non_negative("slip_floor", self.slip_floor, "effort units")
        require_in_range("close_request", self.close_request, 0.0, 100.0, "gripper units", False)
        if self.open_request is not None:
            require_in_range("open_request", self.open_request, 0.0, 100.0, "gripper units", False)
        require_positive("damage_strain_pct", self.damage_strain_pct, "%")
        ss = self.score_strain_pct
        if len(ss) != 3 or any(b <= a for a, b in zip(ss, ss[1:], strict=False)) or ss[0] <= 0:
            raise ValueError(
                f"score_strain_pct={ss!r} is invalid: expected 3 increasing strains (%) for "
                "scores 1, 2 and 3"
            )

    def trial_keys(self) -> list[tuple[str, str, int]]:
        return [
            (m.label, o, s) for m in self.parsed_methods for o in self.objects for s in self.seeds
        ]


# -- operator ---------------------------------------------------------------------------------
class Operator(Protocol):
    def place(self, method: str, label: str, seed: int) -> None: ...

    def score(self, method: str, label: str, seed: int) -> int: ...


def parse_score(answer: str) -> int:
    """A damage score 0-3 from the operator's answer; ValueError naming what is accepted."""
    text = str(answer).strip()
    if text in ("0", "1", "2", "3"):
        return int(text)
    raise ValueError(f"damage score {answer!r} is invalid: expected 0, 1, 2 or 3 ({SCORE_HELP})")


class ConsoleOperator:
    """Prompts on the terminal; 'q' at any prompt stops the session."""

    def __init__(self, ask: Callable[[str], str] = input, say: Callable[[str], None] = print):
        self.ask, self.say = ask, say

    def _ask(self, prompt: str) -> str:
        try:
            answer = self.ask(prompt)
        except EOFError:  # stdin closed (Ctrl-D, or not a terminal): nobody can answer
            raise TrialAborted("end of input at the operator prompt") from None
        if answer.strip().lower() in ("q", "quit"):
            raise TrialAborted("operator quit")
        return answer

    def place(self, method: str, label: str, seed: int) -> None:
        self._ask(
            f"[{method} / {label} / seed {seed}] place the {label} object between the "
            "open jaws, then press Enter (q quits): "
        )

    def score(self, method: str, label: str, seed: int) -> int:
        while True:
            answer = self._ask(f"damage score of the {label} object ({SCORE_HELP}; q quits): ")
            try:
                return parse_score(answer)
            except ValueError as e:
                self.say(str(e))


def damage_score_from_strain(
    true_strain: np.ndarray,
    score_strain_pct: Iterable[float] = (1.5, 3.0, 6.0),
    min_ticks: int = DAMAGE_TICKS,
) -> int:
    """The simulation's stand-in for the visual score: the highest score whose strain line
    the true strain stayed above for >= min_ticks consecutive ticks (0 if none).

    Score >= 1 is the paper's damage rule (1.5 % for 5 ticks); 3 % is the visible-damage
    onset the paper cites (Li et al.), 6 % our "crushed".
    """
    strain = np.asarray(true_strain, dtype=float)
    score = 0
    for i, line in enumerate(score_strain_pct, start=1):
        if strain.size and longest_run_above(strain, line / 100.0) >= min_ticks:
            score = i
    return score


# -- one trial --------------------------------------------------------------------------------
@dataclass
class TrialRecord:
    method: str
    object: str
    seed: int
    controller: str
    epsilon_pct: float
    success: bool
    damage_score: int
    damaged: bool
    timeout: bool
    contact_tick: int  # ticks since the close began (-1: never)
    commit_tick: int
    closing_ticks: int  # ticks outside warm-up before the commit (or the timeout)
    grip_effort: float  # mean F_hat over the 20-tick hold, effort units (Table 3's F_hat)
    grip_force_n: float
    top_min_effort: float  # min F_hat over the top hold, effort units (vs the slip floor)
    peak_r_hat_pct: float  # max r_hat from the contact latch on
    settled_r_hat_pct: float  # median r_hat over the last 10 hold ticks
    true_peak_pct: float  # simulation only, else NaN
    true_settled_pct: float
    score_source: str  # "operator" | "simulation"
    episode_index: int  # in the recorded dataset, -1 without one
    started_at: str

    @classmethod
    def columns(cls) -> list[str]:
        return [f.name for f in dataclasses.fields(cls)]

    @property
    def key(self) -> tuple[str, str, int]:
        return (self.method, self.object, self.seed)


class TrialRobot(Protocol):
    config: object
    observation_features: dict

    def get_observation(self) -> dict: ...

    def send_action(self, action: dict) -> dict: ...


class TrialRunner:
    """Runs trials on one connected robot; `record(obs, action)` sees every tick."""

    def __init__(
        self,
        robot: TrialRobot,
        cfg: ProtocolConfig,
        operator: Operator,
        record: Callable[[dict, dict], None] | None = None,
    ):
        self.robot, self.cfg, self.operator = robot, cfg, operator
        self.record = record
        rcfg = robot.config
        self.alpha = float(rcfg.control.alpha)
        self.period = float(rcfg.control.control_period_s)
        self.open_pos = (
            cfg.open_request
            if cfg.open_request is not None
            else float(getattr(rcfg, "open_pos", 50.0))
        )
        self.simulated = tm.TRUE_STRAIN in robot.observation_features
        self._next_t: float | None = None
        self.obs: dict = {}

    def _tick(self, arm: dict[str, float] | None, gripper: float) -> dict:
        """One control tick as lerobot-record runs it: observe, then act on it.

        Returns this tick's observation (taken before its action); arm=None holds the pose
        just observed.
        """
        if self.cfg.pace and not self.simulated:
            self._pace()
        obs = self.obs = self.robot.get_observation()
        if arm is None:
            arm = self._pose()
        action = {**{f"{j}.pos": float(v) for j, v in arm.items()}, GRIPPER_POS: float(gripper)}
        self.robot.send_action(action)
        if self.record is not None:
            self.record(obs, action)
        return obs

    def _pace(self) -> None:
        now = time.perf_counter()
        if self._next_t is None or now > self._next_t + self.period:
            self._next_t = now
        else:
            time.sleep(max(0.0, self._next_t - now))
        self._next_t += self.period

    def _pose(self) -> dict[str, float]:
        return {j: float(self.obs[f"{j}.pos"]) for j in ARM}

    def _lift_targets(self, start: dict[str, float]) -> list[dict[str, float]]:
        """Per-tick arm goals of the lift, from `start`."""
        out, prev = [], dict(start)
        for wp in self.cfg.lift:
            goal = dict(prev)
            for j, v in wp.joints.items():
                goal[j] = start[j] + v if self.cfg.lift_relative else v
            for i in range(1, wp.ticks + 1):
                f = i / wp.ticks
                out.append({j: prev[j] + f * (goal[j] - prev[j]) for j in ARM})
            prev = goal
        return out

    def run(self, method: Method, label: str, seed: int, episode_index: int = -1) -> TrialRecord:
        cfg = self.cfg
        started = time.strftime("%Y-%m-%dT%H:%M:%S")
        before = [self._tick(None, self.open_pos)]  # open first, so the object can be placed
        start = self._pose()
        before += [self._tick(start, self.open_pos) for _ in range(2)]
        if not self.simulated:
            self.operator.place(method.label, label, seed)
        before += [self._tick(start, self.open_pos) for _ in range(cfg.open_ticks)]

        # Close: the controller takes its baseline at rest (close_during_warmup=false on
        # hardware), then closes; closing ticks count from the end of the warm-up.
        frames: list[dict] = []
        closing = 0
        contact_at = commit_at = -1  # indices into frames
        while True:
            obs = self._tick(start, cfg.close_request)
            tick = len(frames)
            frames.append(obs)
            active = obs.get(tm.ACTIVE, 1.0) > 0.5
            phase = int(round(obs[tm.PHASE]))
            if contact_at < 0 and obs[tm.CONTACT] > 0.5:
                contact_at = tick
            if active and phase == Phase.HOLD:
                commit_at = tick
                break
            if active and phase != Phase.WARMUP:
                closing += 1
            if closing >= cfg.timeout_ticks:
                break
            if not active and tick >= 25:
                raise RuntimeError(
                    f"the gripper did not start a grasp within {tick} ticks of the close "
                    f"request close_request={cfg.close_request:g}: is the jaw already closed "
                    "further than that, or the robot's controller 'off'?"
                )
        # Ticks count from the controller's tick 0 (as dsgrasp-audit does): the frame whose
        # request started the grasp, one before the first frame showing it active. The gate
        # may start it in the open phase already (a jaw resting a hair more open than its
        # goal reads as a request to close), so look there too.
        timeline = before + frames
        first = next((i for i, o in enumerate(timeline) if o.get(tm.ACTIVE, 1.0) > 0.5),
                     len(before))
        origin = max(first - 1, 0)
        contact_tick = len(before) + contact_at - origin if contact_at >= 0 else -1
        commit_tick = len(before) + commit_at - origin if commit_at >= 0 else -1
        timeout = commit_tick < 0
        hold = [self._tick(start, cfg.close_request) for _ in range(cfg.hold_ticks)]
        path = self._lift_targets(start)
        lift = [self._tick(goal, cfg.close_request) for goal in path]
        top_goal = path[-1] if path else start
        top = [self._tick(top_goal, cfg.close_request) for _ in range(cfg.top_hold_ticks)]
        release = [self._tick(top_goal, self.open_pos) for _ in range(3)]
        back = path[::-1] + [start]
        release += [
            self._tick(
                back[min(len(back) - 1, (i + 1) * len(back) // cfg.return_ticks)], self.open_pos
            )
            for i in range(cfg.return_ticks)
        ]

        f_hold = np.array([o[tm.FORCE_HAT] for o in hold])
        r_hold = np.array([o[tm.STRAIN_HAT] for o in hold])
        f_top = np.array([o[tm.FORCE_HAT] for o in top])
        top_min_effort = float(np.min(f_top)) * self.alpha
        # The grasp lasts until the open request: the first release tick still observes it.
        everything = timeline[origin:] + hold + lift + top + release[:1]
        after_contact = everything[contact_tick:] if contact_tick >= 0 else []
        r_peak = max((o[tm.STRAIN_HAT] for o in after_contact), default=float("nan"))
        if self.simulated:
            true = np.array([o[tm.TRUE_STRAIN] for o in everything + release[1:]])
            score = damage_score_from_strain(true, cfg.score_strain_pct, cfg.damage_ticks)
            source = "simulation"
            true_peak = float(np.max(true)) * 100
            true_settled = float(np.median([o[tm.TRUE_STRAIN] for o in hold[-10:]])) * 100
        else:
            score = self.operator.score(method.label, label, seed)
            source = "operator"
            true_peak = true_settled = float("nan")
        eps = frames[-1][tm.EPSILON] * 100
        return TrialRecord(
            method=method.label,
            object=label,
            seed=seed,
            controller=method.controller,
            epsilon_pct=float(eps),
            success=bool(top_min_effort > cfg.slip_floor),
            damage_score=score,
            damaged=score >= 1,
            timeout=timeout,
            contact_tick=contact_tick,
            commit_tick=commit_tick,
            closing_ticks=closing,
            grip_effort=float(np.mean(f_hold)) * self.alpha,
            grip_force_n=float(np.mean(f_hold)),
            top_min_effort=top_min_effort,
            peak_r_hat_pct=float(r_peak) * 100,
            settled_r_hat_pct=float(np.median(r_hold[-10:])) * 100,
            true_peak_pct=true_peak,
            true_settled_pct=true_settled,
            score_source=source,
            episode_index=episode_index,
            started_at=started,
        )


# -- the CSV ----------------------------------------------------------------------------------
def read_records(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        if reader.fieldnames and reader.fieldnames != TrialRecord.columns():
            raise ValueError(
                f"{path} has columns {reader.fieldnames}, not a dsgrasp-trial CSV of this "
                f"version (expected {TrialRecord.columns()}); choose another --csv_path"
            )
        rows = list(reader)
    for i, row in enumerate(rows, start=2):
        if None in row or None in row.values():
            raise ValueError(
                f"{path} line {i} has {sum(v is not None for v in row.values())} of "
                f"{len(TrialRecord.columns())} fields (a session killed while writing it?); "
                "delete that line to resume, its trial runs again"
            )
    return rows


def done_keys(rows: list[dict]) -> set[tuple[str, str, int]]:
    return {(r["method"], r["object"], int(r["seed"])) for r in rows}


def append_record(path: Path, rec: TrialRecord) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    new = not path.is_file() or path.stat().st_size == 0
    with path.open("a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=TrialRecord.columns())
        if new:
            writer.writeheader()
        writer.writerow(dataclasses.asdict(rec))
        fh.flush()


# -- Table 3 ----------------------------------------------------------------------------------
def _truthy(v) -> bool:
    return str(v).strip().lower() in ("1", "true", "yes")


def summary_rows(rows: list[dict], methods: list[str], objects: list[str]) -> list[dict]:
    """Grasp, damage, timeout (%) and mean F_hat (effort units) per (method, object)."""
    out = []
    for m in methods:
        for o in objects:
            cell = [r for r in rows if r["method"] == m and r["object"] == o]
            if not cell:
                continue
            n = len(cell)
            out.append(
                {
                    "method": m,
                    "object": o,
                    "n": n,
                    "grasp_pct": 100.0 * sum(_truthy(r["success"]) for r in cell) / n,
                    "damage_pct": 100.0 * sum(_truthy(r["damaged"]) for r in cell) / n,
                    "timeout_pct": 100.0 * sum(_truthy(r["timeout"]) for r in cell) / n,
                    "mean_f_hat": float(np.mean([float(r["grip_effort"]) for r in cell])),
                }
            )
    return out


def table3(rows: list[dict], methods: list[str], objects: list[str]) -> str:
    """The summary in the layout of the paper's Table 3."""
    lines = [
        f"{'Method':<22}{'Object':<10}{'n':>3}{'Grasp':>8}{'Damage':>8}{'Timeout':>9}"
        f"{'Mean F_hat':>12}"
    ]
    prev = None
    for s in summary_rows(rows, methods, objects):
        if prev is not None and s["method"] != prev:
            lines.append("")
        prev = s["method"]
        lines.append(
            f"{_method_title(s['method']):<22}{s['object']:<10}{s['n']:>3}"
            f"{s['grasp_pct']:>7.0f}%{s['damage_pct']:>7.0f}%{s['timeout_pct']:>8.0f}%"
            f"{s['mean_f_hat']:>12.3g}"
        )
    return "\n".join(lines)


def _method_title(label: str) -> str:
    if label.startswith("strain@"):
        return f"Proposed (eps={label.split('@')[1]}%)"
    return {"fixed_low": "Fixed-low", "fixed_high": "Fixed-high"}.get(label, label)


# -- the session ------------------------------------------------------------------------------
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
