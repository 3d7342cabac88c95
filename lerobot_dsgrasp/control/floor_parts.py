"""The certified floor in its parts (control/certificate.py computes them)."""

from __future__ import annotations

from dataclasses import dataclass, fields


@dataclass(frozen=True)
class FloorParts:
    """The certified floor and what it is made of, each a strain (fraction of D).

    threshold + offset + phase + slow_window is the noise-free latch (the paper's floor with
    the slow window and the offset); baseline_noise and latch_noise are what the noise adds at
    the stated risk; lag and goal_tick are travel that can follow the latch sample.
    """

    threshold: float  # dI_th / (alpha k_min D)
    offset: float  # -b / (alpha k_min D): a free-closing reading below the rest level delays
    phase: float  # one fast tick: contact can begin just after a sample
    slow_window: float  # N_persist - 1 slow ticks between the first crossing and the latch
    baseline_noise: float  # the baseline estimator's error at the risk
    latch_noise: float  # late crossings and broken persistence runs at the risk
    lag: float  # one slow tick of jaw travel between the latch sample and the corrected goal
    goal_tick: float  # one step of the goal's resolution (hardware)
    risk: float  # the per-grasp probability that the latch spends more than this floor
    # the admitted model (control/admitted.py): the level's drift below the baseline and the
    # quantum, like a higher threshold; the travel a late effort and a lagging servo add
    drift: float = 0.0
    timing: float = 0.0

    @property
    def latch(self) -> float:
        """The (1 - risk) quantile of the true strain at the latch sample."""
        return (
            self.threshold
            + self.offset
            + self.phase
            + self.slow_window
            + self.baseline_noise
            + self.latch_noise
            + self.drift
            + self.timing
        )

    @property
    def total(self) -> float:
        return self.latch + self.lag + self.goal_tick

    def as_dict(self) -> dict[str, float]:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["latch"] = self.latch
        out["total"] = self.total
        return out

    def describe(self) -> str:
        pct = {k: v * 100 for k, v in self.as_dict().items() if k != "risk"}
        return (
            f"certified floor {pct['total']:.3f} % at risk {self.risk:.0e}, the latch's half of "
            f"the per-grasp risk {2 * self.risk:.0e} (the strain bound at the latch takes the "
            f"other half) = threshold "
            f"{pct['threshold']:.3f} + drift {pct['drift']:.3f} + offset {pct['offset']:.3f} + "
            f"phase {pct['phase']:.3f} + timing {pct['timing']:.3f} + "
            f"slow window {pct['slow_window']:.3f} + baseline noise {pct['baseline_noise']:.3f} "
            f"+ latch noise {pct['latch_noise']:.3f} + lag {pct['lag']:.3f} + goal tick "
            f"{pct['goal_tick']:.3f} (%)"
        )
