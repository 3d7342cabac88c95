"""One trial of the hardware protocol on a connected robot, tick by tick as lerobot-record
runs it (observe, then act), measured into a `TrialRecord`."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

import numpy as np

from lerobot_dsgrasp.control import Phase
from lerobot_dsgrasp.gripper import telemetry as tm

from .protocol import (
    ARM,
    GRIPPER_POS,
    Method,
    Operator,
    ProtocolConfig,
    TrialFaulted,
    damage_score_from_strain,
)
from .records import TrialRecord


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
        # The simulation reports its ground truth in robot.telemetry (never as an observation).
        self.simulated = tm.TRUE_STRAIN in getattr(robot, "telemetry", {})
        self._next_t: float | None = None
        self.obs: dict = {}

    def _tick(self, arm: dict[str, float] | None, gripper: float) -> dict:
        """One control tick as lerobot-record runs it: observe, then act on it.

        Returns this tick's observation (taken before its action); arm=None holds the pose
        just observed.
        """
        if self.cfg.pace and not self.simulated:
            self._pace()
        obs = self.robot.get_observation()
        if self.simulated:  # the ground truth the simulation's damage score reads
            obs = {**obs, **{k: v for k, v in self.robot.telemetry.items() if k not in obs}}
        self.obs = obs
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
        started_at = time.strftime("%Y-%m-%dT%H:%M:%S")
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
        started, fault_code = False, 0
        while True:
            obs = self._tick(start, cfg.close_request)
            tick = len(frames)
            frames.append(obs)
            active = obs.get(tm.ACTIVE, 1.0) > 0.5
            phase = int(round(obs[tm.PHASE]))
            if started and not active:  # the controller aborted the close (and reopened)
                fault_code = int(round(obs.get(tm.FAULT_CODE, 0.0)))
                break
            started = started or active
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
        first = next(
            (i for i, o in enumerate(timeline) if o.get(tm.ACTIVE, 1.0) > 0.5), len(before)
        )
        origin = max(first - 1, 0)
        contact_tick = len(before) + contact_at - origin if contact_at >= 0 else -1
        commit_tick = len(before) + commit_at - origin if commit_at >= 0 else -1
        timeout = commit_tick < 0 and not fault_code
        hold = [self._tick(start, cfg.close_request) for _ in range(cfg.hold_ticks)]
        # An aborted close reopened the jaw: nothing is held, so nothing is lifted.
        path = [] if fault_code else self._lift_targets(start)
        lift = [self._tick(goal, cfg.close_request) for goal in path]
        top_goal = path[-1] if path else start
        top = [
            self._tick(top_goal, cfg.close_request)
            for _ in range(0 if fault_code else cfg.top_hold_ticks)
        ] or hold[-1:]
        release = [self._tick(top_goal, self.open_pos) for _ in range(3)]
        back = path[::-1] + [start]
        release += [
            self._tick(
                back[min(len(back) - 1, (i + 1) * len(back) // cfg.return_ticks)], self.open_pos
            )
            for i in range(cfg.return_ticks)
        ]

        faulty = sum(
            o.get(tm.FAULT, 0.0) > 0.5 or o.get(tm.POSITION_STALE, 0.0) > 0.5
            for o in timeline + hold + lift + top + release
        )
        if faulty:
            raise TrialFaulted(
                f"trial {method.label}/{label}/seed {seed} ran through {faulty} ticks of rejected"
                " samples (bus faults; the object was held through them and the gripper has "
                "opened): it is not recorded, its metrics would read held values; check the "
                "bus, then rerun the same command to resume"
            )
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
            started_at=started_at,
            fault_code=fault_code,
        )
