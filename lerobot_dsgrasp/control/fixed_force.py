"""The fixed-force baselines fixed_low and fixed_high (paper 3.6).

v_close until the first threshold crossing, then v_slow through the persistence window and
after the latch; a = 0 if F_hat - F_hat_c >= F_th else v_slow, evaluated every tick.
fixed_low is F_th = 0 (stop on contact). Neither reads D or k_min.
"""

from __future__ import annotations

from .controller import GraspController
from .detector import ContactDetector
from .spec import GraspSpec
from .validation import require_in_range, require_non_negative


class FixedForceController(GraspController):
    def __init__(
        self,
        spec: GraspSpec,
        detector: ContactDetector,
        *,
        alpha: float,
        v_close: float,
        v_slow: float,
        f_th: float,
        **common,
    ):
        self.v_slow = require_in_range("v_slow", v_slow, 0.0, v_close, "m/s, at most v_close")
        self.f_th = require_non_negative("f_th", f_th, "N")
        super().__init__(spec, detector, alpha=alpha, v_close=v_close, **common)

    def _law(self) -> float:
        s = self.state
        if not s.latched:
            return self.v_slow if self.detector.run > 0 else self.v_close
        return 0.0 if s.f_hat - s.f_hat_c >= self.f_th else self.v_slow
