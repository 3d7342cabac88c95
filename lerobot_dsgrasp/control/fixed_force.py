"""The fixed-force baselines fixed_low and fixed_high (paper 3.6).

v_close until the first threshold crossing, then v_slow "through the persistence window and
the post-latch approach" (also after a broken persistence run: the window stays open);
a = 0 if F_hat - F_hat_c >= F_th else v_slow, evaluated every tick. The close commits on the
first tick the stop predicate holds (not by speed: a v_slow below the commit fraction of
v_close would otherwise commit at the latch while still closing). fixed_low is F_th = 0 (stop
on contact). Neither reads D or k_min, and both keep the paper's behaviour for its Table 3:
a close that never latches times out, nothing aborts.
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
        require_in_range("v_slow", v_slow, 0.0, v_close, "m/s, at most v_close")
        self.f_th = require_non_negative("f_th", f_th, "N")
        super().__init__(spec, detector, alpha=alpha, v_close=v_close, v_slow=v_slow, **common)

    def _stop(self) -> bool:
        s = self.state
        return s.f_hat - s.f_hat_c >= self.f_th

    def _commits(self, command: float) -> bool:
        return self._stop()

    def _law(self) -> float:
        if not self.state.latched:
            return self._approach_speed()
        return 0.0 if self._stop() else self.v_slow
