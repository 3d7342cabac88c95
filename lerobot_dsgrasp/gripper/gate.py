"""The gripper command path of both robots and the processor step (docs/lerobot.md, "What
happens to the gripper command").

Each tick a gripper request (a position in LeRobot's 0-100 units, or in `epsilon` mode a
strain bound in percent) becomes the goal position actually sent:

- a request more closed than the jaw by more than `open_deadband` starts (or continues) a
  grasp: the controller of `lerobot_dsgrasp.control` closes to contact, follows its law and
  holds, its velocity realised by moving the goal each tick, never past the request;
- a request more open than that passes through and ends the grasp; the next close re-arms
  the controller once the jaw has reached the open goal (OPEN_STALL_WARN_TICKS);
- a smaller closing request is held, never passed through (nothing creeps the jaw shut).

A close the controller aborts (`control/faults.py`) reopens to where it started and is not
retried until the request has opened past the dead-band. `goal_grid` rounds each goal toward
open on a bus that truncates it to raw ticks.

Sample faults (unreadable or implausible position/effort) make the controller hold: the goal
never moves toward closing on a rejected sample (also with controller `off`). After
`max_consecutive_faults` rejected samples in a row during a grasp before the contact latch,
or while a close is requested outside one, `GripperFaultError` is raised. Once the latch has
fired an object is in the jaw: faults then hold the goal for as long as they last and never
raise (raising ends the recording, and LeRobot's disconnect would turn the torque off and
drop the object); a warning says so once per burst.
"""

from __future__ import annotations

import logging
import math

from lerobot_dsgrasp.control import EPSILON_MAX, ControllerConfig, FaultCode, StrainController
from lerobot_dsgrasp.gripper import telemetry as tm
from lerobot_dsgrasp.gripper.controllers import build_controller, toward_open
from lerobot_dsgrasp.gripper.gate_notices import OPEN_STALL_WARN_TICKS, GateNotices  # noqa: F401

CONTROLLERS = ("strain", "fixed_low", "fixed_high", "off")
ACTION_MODES = ("position", "epsilon")
POS_MIN, POS_MAX = 0.0, 100.0
logger = logging.getLogger(__name__)

_isfinite = math.isfinite


class GripperFaultError(RuntimeError):
    """The gripper could not be sensed for too long during a grasp (it was held meanwhile)."""


class GripperGate(GateNotices):
    """Gripper request in, goal position out; see the module docstring."""

    def __init__(
        self,
        control: ControllerConfig,
        *,
        controller: str = "strain",
        action_mode: str = "position",
        close_dir: float = -1.0,
        units_per_m: float,
        closed_pos: float = 0.0,
        open_deadband: float = 1.0,
        open_pos: float = 50.0,
        epsilon_open_below_pct: float = 0.1,
        epsilon_max_pct: float = 3.0,
        max_consecutive_faults: int = 5,
        goal_grid: tuple[float, float] | None = None,
    ):
        self.controller_name = controller
        self.action_mode = action_mode
        self._install(control)
        self.close_dir = close_dir
        self.units_per_m = units_per_m
        self.z_closed = close_dir * closed_pos
        self.open_deadband = open_deadband
        self.open_pos = open_pos
        self.epsilon_open_below_pct = epsilon_open_below_pct
        self.epsilon_max_pct = epsilon_max_pct
        self.max_consecutive_faults = max_consecutive_faults
        # raw = a * goal + b on the bus, truncated there; None: the goal is sent as a float
        self.goal_grid = goal_grid
        self.n_aborts = 0
        self._refusing = False  # an aborted close: no new one until the request opens
        self._fault_code = FaultCode.NONE
        self._z_start = 0.0
        self.active = False
        self.n_grasps = 0  # grasps started so far; the sim robot respawns its object on a new one
        self.n_releases = 0
        self.sample_fault = False
        self.consecutive_faults = 0
        self._pos: float | None = None
        self._gap: float | None = None
        self._effort: float | None = None
        self._z_goal = 0.0
        self._last_sent: float | None = None
        self._last_written: float | None = None
        self._open_stall_ticks = 0
        self._open_stall_warned = False
        self._before: tuple[float, float | None, float | None] = (0.0, None, None)
        self._holding_warned = False
        self._mode_warned = False

    @property
    def holding(self) -> bool:
        """An object is in the jaw: a grasp is in progress and its contact latch fired."""
        return self.active and bool(self.ctrl.state.latched)

    @property
    def goal_in_force(self) -> float | None:
        """The goal last written before this tick's command (None: none yet)."""
        return self._before[2]

    @property
    def goal_as_asked(self) -> float | None:
        """The goal last sent as the controller asked it, before `goal_grid` rounded it."""
        return self._last_sent

    def hold_back(self) -> None:
        """This tick's goal did not reach the servo (a bus fault): keep the goal in force, so
        the next tick continues from it and never jumps further closed."""
        _, sent, written = self._before
        if written is not None:
            self._z_goal = min(self._z_goal, self.close_dir * written)
        self._last_sent, self._last_written = sent, written

    def _install(self, control: ControllerConfig) -> None:
        self.ctrl = build_controller(control, self.controller_name)
        self.dt = control.control_period_s
        if isinstance(self.ctrl, StrainController):
            self.epsilon_range = self.ctrl.certified_epsilon_range
        else:
            self.epsilon_range = None

    def replace_controller(self, control: ControllerConfig) -> None:
        """Swap in a new controller config between grasps (the sim gives each cube its D)."""
        if self.active:
            raise RuntimeError("cannot replace the grasp controller during a grasp")
        self._install(control)

    # -- per tick ----------------------------------------------------------------------------
    def observe(self, pos: float | None, gap_m: float | None, effort: float | None) -> None:
        """This tick's gripper sample; None (or non-finite) for anything unreadable."""
        ok = all(v is not None and _isfinite(v) for v in (pos, gap_m, effort))
        self.sample_fault = not ok
        if pos is not None and _isfinite(pos):
            # The jaw position alone is enough to tell a close request from an open one.
            self._pos = float(pos)
        if ok:
            self._gap, self._effort = float(gap_m), float(effort)
            self.consecutive_faults = 0
        else:
            self.consecutive_faults += 1
        if self.consecutive_faults < self.max_consecutive_faults:
            self._holding_warned = False
        if self.active:
            self._step()
            if self.consecutive_faults >= self.max_consecutive_faults:
                if self.holding:
                    self._warn_holding()
                    return
                raise GripperFaultError(
                    f"gripper position/effort unreadable for {self.consecutive_faults} "
                    f"consecutive ticks during a grasp (max_consecutive_faults="
                    f"{self.max_consecutive_faults}); the jaw was held at goal "
                    f"{self._last_sent}, last fault: {self.ctrl.state.fault or 'sample rejected'}"
                )

    def command(self, request: float | None) -> float | None:
        """The gripper goal to send for this tick's request; None: leave the goal alone.

        None only happens before anything was sent, when there is nothing safe to send: the
        request is broken or the jaw has never been sensed (so a close cannot be told from an
        open). Callers then omit the gripper from the bus write.
        """
        self._before = (self._z_goal, self._last_sent, self._last_written)
        if request is None or not _isfinite(request) or self._pos is None:
            # A broken request, or one that cannot be classified, never moves the jaw.
            return self._hold()
        if self._refusing:
            if not self._opens(request):
                # still asking to close: hold the goal where the abort reopened it
                return self._send(self.close_dir * self._z_goal)
            self._refusing = False
            self._fault_code = FaultCode.NONE
        stalled = self._open_stall_ticks
        if self.action_mode == "epsilon":
            goal = self._command_epsilon(request)
        else:
            goal = self._command_position(request)
        if self._open_stall_ticks == stalled:
            self._open_stall_ticks = 0  # this tick's close was not refused for the open goal
        if self.controller_name == "off":
            if self.sample_fault and self._closes_from_goal(request):
                return self._hold()  # pass-through, but never closing on a rejected sample
            return self._send(request)  # the shadow estimator ran above; the jaw follows
        return self._hold() if goal is None else self._send(goal)

    def hold_goal(self) -> float | None:
        """The goal of a tick with no request (LeRobot's `Robot.hold()`): the committed goal
        stays, the controller's motion held back to it (and told so) as for a request that
        stops closing; a step toward open it took (an abort's reopening) goes through. None:
        nothing was ever sent (the servo keeps its goal)."""
        self._before = (self._z_goal, self._last_sent, self._last_written)
        committed = self._last_written
        if committed is None:
            return None
        z_committed = self.close_dir * committed
        if self.active:
            self._hold_back_to(z_committed)
        if self._z_goal < z_committed and (self.active or self._refusing):
            return self._send(self.close_dir * self._z_goal)
        return committed

    def _hold(self) -> float | None:
        return self._last_written

    def _closes_from_goal(self, request: float) -> bool:
        ref = self._last_written if self._last_written is not None else self._pos
        return self.close_dir * (request - ref) > 0.0

    def _opens(self, request: float) -> bool:
        """The request asks to open: below the epsilon-mode open bound, or more open than the
        jaw by the dead-band."""
        if self.action_mode == "epsilon":
            return request < self.epsilon_open_below_pct
        return self.close_dir * request < self.close_dir * self._pos - self.open_deadband

    # -- the two request encodings -----------------------------------------------------------
    def _command_position(self, request: float) -> float | None:
        cd = self.close_dir
        z_r, z_p = cd * request, cd * self._pos
        if self.active:
            if z_r < z_p - self.open_deadband:
                self._release()
                return request
            self._hold_back_to(z_r)
        elif z_r > z_p + self.open_deadband and (
            self._last_sent is None or z_r > cd * self._last_sent
        ):
            # Only a request beyond the goal already in force starts a grasp: a jaw resting a
            # little short of its goal (servo position error) must not turn a repeated request
            # into an empty grasp.
            if self.sample_fault:
                return self._refuse_close()  # never start closing on a rejected sample
            if self._still_opening():
                return self._refuse_while_opening()
            self._start()
            self._hold_back_to(z_r)
        elif z_r <= cd * (self._last_sent if self._last_sent is not None else self._pos):
            return request  # opens (or keeps) the goal in force: pass through
        else:
            # A close smaller than the dead-band is held, not passed through: passing it would
            # let a slowly closing leader arm creep the jaw shut a dead-band per tick.
            return None
        return cd * self._z_goal

    def _command_epsilon(self, request_pct: float) -> float | None:
        if request_pct < self.epsilon_open_below_pct:
            if self.active:
                self._release()
            return self.open_pos
        if request_pct > EPSILON_MAX * 100.0:
            return self._not_a_bound(request_pct)
        lo, hi = self.epsilon_range[0], self.epsilon_max_pct / 100.0
        # Every bound a policy can emit maps into the certified range (paper 6.6): below
        # the floor it is raised to the floor, above epsilon_max_pct clipped to it.
        eps = min(max(request_pct / 100.0, lo), hi)
        if not self.active:
            if self.sample_fault:
                return self._refuse_close()
            if self._still_opening():
                return self._refuse_while_opening()
            self._start(epsilon=eps)
        elif eps != self.ctrl.state.epsilon:
            self.ctrl.set_epsilon(eps)
        self._hold_back_to(self.z_closed)
        return self.close_dir * self._z_goal

    def _hold_back_to(self, z_max: float) -> None:
        """The goal never closes past z_max (the request, or the closed end); what the
        controller commanded beyond it was not applied, and the controller is told so."""
        if self._z_goal > z_max:
            self.ctrl.goal_held_back((self._z_goal - z_max) / self.units_per_m)
            self._z_goal = z_max

    def _still_opening(self) -> bool:
        """The jaw is still more closed than the open goal in force (it has not got there yet
        since a release, or something holds it). A grasp started now would take its effort
        baseline I0 with the jaw maybe still squeezing the last object, and r_hat would then
        under-read the squeeze by that load: hold the open goal until the jaw reaches it."""
        if self._last_sent is None:
            return False
        return self.close_dir * (self._pos - self._last_sent) > self.open_deadband

    def _refuse_close(self) -> None:
        """A close asked for while the samples are rejected: held, and after
        max_consecutive_faults rejected samples an error (else the gripper just never closes)."""
        if self.consecutive_faults >= self.max_consecutive_faults:
            raise GripperFaultError(
                f"gripper position/effort unreadable for {self.consecutive_faults} consecutive "
                f"ticks (max_consecutive_faults={self.max_consecutive_faults}) while a close "
                "was requested; the grasp was not started"
            )
        return None

    # -- grasp lifecycle ---------------------------------------------------------------------
    def _start(self, epsilon: float | None = None) -> None:
        self.ctrl.reset()
        if epsilon is not None:
            self.ctrl.set_epsilon(epsilon)
        self._open_stall_warned = False  # the jaw opened after all: warn again next time
        self.active = True
        self.n_grasps += 1
        self._fault_code = FaultCode.NONE
        self._z_goal = self._z_start = self.close_dir * self._pos
        # The sample that triggered the close is this tick's: act on it now, not a tick late.
        self._step()

    def _release(self) -> None:
        self.active = False
        self.n_releases += 1

    def _step(self) -> None:
        if self.sample_fault:
            v = self.ctrl.step(None, None)
        else:
            v = self.ctrl.step(self._gap, self._effort)
        self._z_goal += v * self.dt * self.units_per_m
        s = self.ctrl.state
        self._fault_code = s.fault_code
        if s.aborted:
            self._abort(s.fault_code)

    def _abort(self, code: FaultCode) -> None:
        """The controller gave up before the latch: reopen to the start, stop asking."""
        self._z_goal = self._z_start
        self.active = False
        self._refusing = True
        self.n_aborts += 1
        logger.warning(
            "gripper close aborted: %s (fault_code %d, %s); the goal reopened to %.2f and the "
            "gripper closes again once the request has opened past the dead-band",
            self.ctrl.state.fault_detail or code.reason,
            int(code),
            code.name,
            self.close_dir * self._z_start,
        )

    def _send(self, goal: float) -> float:
        goal = min(max(goal, POS_MIN), POS_MAX)
        # Requests are told apart against the goal as asked; the bus gets it on its grid.
        self._last_sent = goal
        self._last_written = (
            toward_open(goal, self.goal_grid, self.close_dir)
            if self.goal_grid is not None
            else goal
        )
        return self._last_written

    def note_sent(self, goal: float) -> None:
        """What the bus actually got (a follower may clip it further, max_relative_target)."""
        if goal != self._last_written:
            self._last_sent = self._last_written = goal

    def reset(self) -> None:
        """Forget the grasp in progress (a new episode or a reconnect)."""
        self.active = False
        self._refusing = False
        self._fault_code = FaultCode.NONE
        self.sample_fault = False
        self.consecutive_faults = 0
        self.ctrl.reset()

    # -- telemetry ---------------------------------------------------------------------------
    def telemetry(self) -> dict[str, float]:
        s = self.ctrl.state
        active = self.active
        goal = self._last_written if self._last_written is not None else (self._pos or 0.0)
        return {
            tm.EFFORT: self._effort if self._effort is not None else 0.0,
            tm.GAP_MM: self._gap * 1e3 if self._gap is not None else 0.0,
            tm.STRAIN_HAT: float(s.r_hat) if active else 0.0,
            tm.FORCE_HAT: float(s.f_hat) if active else 0.0,
            tm.EPSILON: float(s.epsilon),
            tm.CONTACT: 1.0 if active and s.latched else 0.0,
            tm.PHASE: float(s.phase) if active else 0.0,
            tm.FAULT: 1.0 if self.sample_fault else 0.0,
            tm.GRIPPER_GOAL: float(goal),
            tm.ACTIVE: 1.0 if active else 0.0,
            tm.FAULT_CODE: float(self._fault_code),
            tm.BUDGET_MM: _mm(s.budget_m) if active else 0.0,
            tm.BASELINE: float(s.i0) if active and s.i0 is not None else 0.0,
            tm.RELIEF_MM: _mm(s.relief_m) if active else 0.0,
            tm.RELIEF_EVENTS: float(s.relief_events) if active else 0.0,
        }


def _mm(value_m: float | None) -> float:
    return 0.0 if value_m is None else float(value_m) * 1e3
