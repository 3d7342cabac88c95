"""The grasp specification: the strain bound and the two object-class priors it needs."""

from __future__ import annotations

from dataclasses import dataclass

from .validation import require_in_range, require_positive

EPSILON_MAX = 0.20  # past 20 % compression a Hookean model of produce means nothing


@dataclass(frozen=True)
class GraspSpec:
    """epsilon (fraction), D (m; None = take it from the jaw gap at the latch), k_min (N/m).

    Object-size-free mode (D = None): the gap at the contact latch is at most the object's
    size along the grasp axis, because the object is already slightly compressed when the
    latch fires, so using it as D makes r_hat an over-estimate and keeps the bound certified.
    It assumes the gap mapping does not over-read the true gap.
    """

    epsilon: float
    diameter_m: float | None
    k_min: float

    def __post_init__(self) -> None:
        require_in_range("epsilon", self.epsilon, 0.0, EPSILON_MAX, "fraction")
        if self.diameter_m is not None:
            require_positive("diameter_m", self.diameter_m, "m")
        require_positive("k_min", self.k_min, "N/m")

    @property
    def auto_diameter(self) -> bool:
        return self.diameter_m is None
