"""The paper's hardware protocol (section 4.2) on any dsgrasp robot, real or simulated: its
config, its methods, the operator, and the damage score.

Per trial: the gripper opens, the operator places the object, the arm rests while the
controller takes its baseline from N_warm = 10 effort samples, the jaw closes (timeout after
500 closing ticks without a commit), holds 20 ticks, the arm lifts along a joint trajectory
and holds at the top. Success: the minimum force proxy over the top hold, in effort units,
exceeds the slip floor (10 load units). Then the gripper opens, the arm returns, and the
operator scores the damage on the paper's 4-point visual scale (0 none ... 3 crushed).

On so101_dsgrasp_sim the score comes from the simulated ground truth instead (see
`damage_score_from_strain`): score >= 1 is exactly the simulation's damage rule.

`hardware.runner` runs one trial, `hardware.session` a resumable session of them,
`hardware.records` keeps the CSV and prints Table 3.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from lerobot_dsgrasp.control.validation import (
    check_finite,
    check_types,
    require_in_range,
    require_int_at_least,
    require_int_in_range,
)
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.sim.metrics import DAMAGE_STRAIN, DAMAGE_TICKS, longest_run_above

ARM = tm.MOTORS[:-1]
GRIPPER_POS = "gripper.pos"
CONTROLLERS = ("strain", "fixed_low", "fixed_high")
PAPER_METHODS = ["strain@0.7", "strain@1.3", "strain@2.0", "fixed_low", "fixed_high"]
MAX_TICKS = 100_000  # a phase of 2000 s at 50 Hz
SCORE_HELP = "0 = no visible damage, 1 = slight marks, 2 = clear dent, 3 = crushed"


class TrialAborted(Exception):
    """The operator stopped the session (the trial in progress is not recorded)."""


class TrialFaulted(RuntimeError):
    """The trial ran through rejected samples (bus faults): the object was held through
    them and the gripper opened at the end, but its metrics would read held values, so it
    is not recorded."""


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
                f"methods=[{text!r}] is invalid: methods entry {text!r} is not strain@<epsilon "
                "%> (e.g. strain@0.7), fixed_low or fixed_high; expected a list of those"
            )
        if not eps:
            return cls(name, name, None)
        label = str(text).strip()
        try:
            value = float(eps)
        except ValueError:
            raise ValueError(
                f"methods=[{text!r}] is invalid: methods entry {text!r} has {eps!r}, not an "
                "epsilon in %; expected strain@<epsilon %> with epsilon in (0, 20]"
            ) from None
        require_in_range(f"methods=[{text!r}]: epsilon", value, 0.0, 20.0, "%")
        return cls(label, name, value)


@dataclass
class LiftWaypoint:
    """Reach `joints` (degrees) in `ticks` control ticks, linearly; offsets from the pose at
    the start of the trial unless the protocol's lift_relative is false."""

    ticks: int = 75
    joints: dict[str, float] = field(default_factory=lambda: {"shoulder_lift": -10.0})

    def __post_init__(self) -> None:
        check_types(self, LiftWaypoint, "lift.")
        require_int_in_range("lift.ticks", self.ticks, 1, MAX_TICKS)
        for name, value in self.joints.items():
            if name not in ARM:
                raise ValueError(
                    f"lift.joints={self.joints!r} is invalid: lift joint {name!r} is not an arm "
                    f"joint; expected keys among {', '.join(ARM)}"
                )
            require_in_range(f"lift.joints.{name}", value, -360.0, 360.0, "degrees", False)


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
        check_types(self, ProtocolConfig)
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
            require_int_at_least(f"seeds={self.seeds!r}: seed", s, 0)
        for name in (
            "open_ticks",
            "hold_ticks",
            "top_hold_ticks",
            "return_ticks",
            "timeout_ticks",
            "damage_ticks",
        ):
            require_int_in_range(name, getattr(self, name), 1, MAX_TICKS)
        require_in_range("slip_floor", self.slip_floor, 0.0, 1e9, "effort units", False)
        require_in_range("close_request", self.close_request, 0.0, 100.0, "gripper units", False)
        if self.open_request is not None:
            require_in_range("open_request", self.open_request, 0.0, 100.0, "gripper units", False)
        require_in_range("damage_strain_pct", self.damage_strain_pct, 0.0, 100.0, "%")
        ss = self.score_strain_pct
        if (
            len(ss) != 3
            or any(b <= a for a, b in zip(ss, ss[1:], strict=False))
            or not ss[0] > 0
            or not ss[-1] <= 100
        ):
            raise ValueError(
                f"score_strain_pct={ss!r} is invalid: expected 3 increasing strains in (0, 100] "
                "% for scores 1, 2 and 3"
            )
        check_finite(self, ProtocolConfig)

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
