"""The gripper's holding load for the telemetry sidecar: load, current and temperature.

Users burn out SO-101 grippers that hold (lerobot#1809, phosphobot#241); these keys show what
a hold costs the servo (docs/hardware.md, "Holding load"). They go to the sidecar only, never
into observation.state, and the controller never reads them.

- `dsgrasp.gripper_load`: |Present_Load|, the reading BusGuard.read_effort already takes
  every tick (no extra read); the simulated robot passes its drive's modelled load instead.
- `dsgrasp.gripper_current_a`: Present_Current (6.5 mA units) in amperes.
- `dsgrasp.gripper_temperature_c`: Present_Temperature, degrees C.
Current and temperature cost a bus round trip each, so the real arm reads them on their own
ticks, never on the same one: Present_Current every CURRENT_PERIOD_TICKS (5 Hz at 50 Hz) and
Present_Temperature every TEMPERATURE_PERIOD_TICKS (once a second): one extra round trip on
6 ticks in 50. Between reads a key keeps its last good value (NaN before the first).

Registers are read through the bus's public `sync_read(name, "gripper", num_retry=...)`, as
BusGuard reads Present_Load (lerobot 0.6's FeetechMotorsBus and 0.7's SerialMotorsBus both
take the register by name). At connect each register is read (up to PROBE_ATTEMPTS times): a
bus that does not offer it (the simulated bus has no temperature; a servo model without the
register raises a KeyError or the like, or, where the bus wraps that in a ConnectionError as
lerobot 0.7 wraps rustypot's RuntimeErrors, fails every attempt) drops its key for the
session, so the sidecar's columns stay fixed and a missing register never becomes a fault.
After that a failed or implausible read is a bus fault of its tick like any other
(`BusGuard.record`): counted, and the tick writes no closing gripper goal.
"""

from __future__ import annotations

import logging
import math
from numbers import Real

from lerobot_dsgrasp.gripper import telemetry as tm

from .bus_guard import GRIPPER, PORT_ERRORS, BusGuard

logger = logging.getLogger(__name__)

CURRENT_PERIOD_TICKS = 10
TEMPERATURE_PERIOD_TICKS = 50
PROBE_ATTEMPTS = 3
CURRENT_UNIT_A = 0.0065  # Present_Current counts 6.5 mA (STS3215)
# register -> (telemetry key, scale to the key's unit, plausible raw range)
REGISTERS = {
    "Present_Current": (tm.GRIPPER_CURRENT, CURRENT_UNIT_A, (0.0, 2000.0)),
    "Present_Temperature": (tm.GRIPPER_TEMPERATURE, 1.0, (0.0, 150.0)),
}


class HoldingReads:
    """One robot session's holding-load telemetry. `schedule`: register -> (period, phase)
    in ticks; a register is read on the ticks where tick % period == phase."""

    def __init__(self, guard: BusGuard, schedule: dict[str, tuple[int, int]] | None = None):
        self.guard = guard
        if schedule is None:
            schedule = {
                "Present_Current": (CURRENT_PERIOD_TICKS, CURRENT_PERIOD_TICKS // 2),
                "Present_Temperature": (TEMPERATURE_PERIOD_TICKS, 0),
            }
        unknown = sorted(set(schedule) - set(REGISTERS))
        if unknown:
            raise ValueError(
                f"schedule registers {unknown} are invalid; accepted: {', '.join(REGISTERS)}"
            )
        self.schedule = dict(schedule)
        self.offered: tuple[str, ...] = ()
        self.values: dict[str, float] = {}
        self.load = math.nan
        self.tick_index = 0
        self.n_reads = 0  # extra round trips made (the probe's included)

    def probe(self) -> None:
        """Read each scheduled register at connect: keep those the bus answers."""
        offered = []
        for register in self.schedule:
            raw = failed = None
            for _ in range(PROBE_ATTEMPTS):
                try:
                    raw = self._sync_read(register)
                    failed = None
                    break
                except PORT_ERRORS as e:
                    failed = e
                except Exception as e:  # the bus does not know the register
                    failed = e
                    break
            if isinstance(failed, PORT_ERRORS):
                logger.warning(
                    "gripper %s did not answer in %d reads at connect (%s): no %s this session",
                    register,
                    PROBE_ATTEMPTS,
                    failed,
                    REGISTERS[register][0],
                )
                continue
            if failed is not None:
                logger.info(
                    "gripper %s is not offered by this bus (%s): no %s",
                    register,
                    type(failed).__name__,
                    REGISTERS[register][0],
                )
                continue
            offered.append(register)
            value = self._value(register, raw)
            if value is not None:
                self.values[register] = value
        self.offered = tuple(offered)
        self.tick_index = 0

    def tick(self, load: float | None) -> None:
        """This tick's load (load units, any sign; None: no good reading) and the registers
        due on it."""
        self.load = math.nan if load is None else abs(float(load))
        n = self.tick_index
        self.tick_index += 1
        for register in self.offered:
            period, phase = self.schedule[register]
            if n % period != phase:
                continue
            try:
                raw = self._sync_read(register)
            except PORT_ERRORS as e:
                self.guard.record(f"read {register}", f"{type(e).__name__}: {e}")
                continue
            value = self._value(register, raw)
            if value is None:
                self.guard.record(f"read {register}", f"implausible gripper value {raw!r}")
            else:
                self.values[register] = value

    def telemetry(self) -> dict[str, float]:
        out = {tm.GRIPPER_LOAD: self.load}
        for register in self.offered:
            out[REGISTERS[register][0]] = self.values.get(register, math.nan)
        return out

    def _sync_read(self, register: str):
        self.n_reads += 1
        return self.guard.bus.sync_read(register, GRIPPER, num_retry=self.guard.num_retry)

    @staticmethod
    def _value(register: str, raw) -> float | None:
        _, scale, (lo, hi) = REGISTERS[register]
        v = raw.get(GRIPPER) if isinstance(raw, dict) else None
        if not isinstance(v, Real) or isinstance(v, bool) or not math.isfinite(v):
            return None
        if not lo <= v <= hi:
            return None
        return float(v) * scale
