"""Deterministic sensor faults a real servo produces, applied to (gap, effort) samples.

Each `Fault` rewrites the sample of one tick (0-based, counted from the close's first
sample) and may keep state (a frozen value). They are what the certificate is tested and
studied against (tests/test_control_guard.py, studies/certificate.py): a bound that a
valid-looking sample can break is not a bound.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Fault:
    """kind, the tick it starts, how long it lasts, and its size (effort units or metres).

    kinds:
      spike        effort + size for `ticks` ticks
      stuck        effort frozen at its value when the fault starts
      drift        effort + size * (t - start) / ticks, growing for `ticks` ticks, then kept
      step         effort + size from the start on
      sign_flip    effort negated (a sign-magnitude glitch) for `ticks` ticks
      zero         effort reads 0 for `ticks` ticks
      mirror       the effort's rise above idle reads with the wrong sign, from the start on
                   (`size` is the idle level the rise is taken from)
      gap_jump     gap + size for `ticks` ticks
      missing      effort (size >= 0) or gap (size < 0) is NaN for `ticks` ticks
      repeat       each effort value is read twice (a bus that returns the last frame)
    """

    kind: str
    start: int = 0
    ticks: int = 1
    size: float = 0.0
    _held: float | None = field(default=None, repr=False)
    _last: float | None = field(default=None, repr=False)

    KINDS = (
        "spike",
        "stuck",
        "drift",
        "step",
        "sign_flip",
        "zero",
        "mirror",
        "gap_jump",
        "missing",
        "repeat",
    )

    def __post_init__(self) -> None:
        if self.kind not in self.KINDS:
            raise ValueError(
                f"Fault.kind={self.kind!r} is invalid; accepted: {', '.join(self.KINDS)}"
            )

    def apply(self, t: int, gap: float, effort: float) -> tuple[float, float]:
        k, t0 = self.kind, self.start
        active = t0 <= t < t0 + self.ticks
        if k == "spike" and active:
            effort += self.size
        elif k == "stuck" and active:
            if self._held is None:
                self._held = effort
            effort = self._held
        elif k == "drift" and t >= t0:
            effort += self.size * min(t - t0, self.ticks) / self.ticks
        elif k == "step" and t >= t0:
            effort += self.size
        elif k == "sign_flip" and active:
            effort = -effort
        elif k == "zero" and active:
            effort = 0.0
        elif k == "mirror" and t >= t0:
            effort = 2.0 * self.size - effort
        elif k == "gap_jump" and active:
            gap += self.size
        elif k == "missing" and active:
            if self.size >= 0:
                effort = float("nan")
            else:
                gap = float("nan")
        elif k == "repeat" and t >= t0:
            if (t - t0) % 2 == 1 and self._last is not None:
                effort = self._last
            self._last = effort
        return gap, effort
