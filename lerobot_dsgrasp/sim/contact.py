"""Hookean calibration of MuJoCo's soft pad-object contact (DESIGN.md section 8).

With solimp = (d, d, ...) the impedance is flat at d, and with a direct-mode solref
(-K, -B) MuJoCo's static contact force per contact point is

    f = K * penetration / ((1 - d) * tran)

where tran = body_invweight0[b1, 0] + body_invweight0[b2, 0] is the diagonal approximation
MuJoCo regularises the contact row with. So K = k_point * (1 - d) * tran gives a contact
point of stiffness k_point. A flat pad pressing a larger cube face touches at its n face
corners, each carrying 1/n of the pad's stiffness. The object of whole-body stiffness k sits
between two such pads in series, so each pad contact must be 2k for the pair to act as k
(delta = total jaw compression = F/k). Naive solref=(-k, -b) is off by (1-d)*tran*n/2:
several times k.

Damping is given as a time constant: B = K * tau makes the viscous part of the force
tau * penetration_rate / penetration relative to the elastic part, small for tau ~ 1 ms at
the closing speeds used here, so what the controller squeezes is (nearly) the spring.
"""

from __future__ import annotations

# Friction rows have no position term: in MuJoCo a stuck contact creeps at
# v = f_t * R_t / B, with R_t = R_normal / impratio and B the friction rows' damping. The
# normal rows' B (from the ~1 ms damping time) leaves a squeezed 50 g cube creeping down the
# pads at 0.3 mm/s at k = 2000; a separate, stiff friction reference (time constant 4 ms, two
# steps, B = 2 / (d * 0.004) = 1000 /s) cuts that ~20x. Positive solref = (timeconst, dampratio).
FRICTION_SOLREF = (0.004, 1.0)
IMPEDANCE = 0.5  # d: flat impedance across the whole (tiny) width
SOLIMP_WIDTH_M = 0.001
POINTS_PER_PAD = 4  # box-on-larger-face: one contact per pad face corner


def hookean_solimp(d: float = IMPEDANCE) -> list[float]:
    """Flat impedance d; width, midpoint and power are irrelevant when dmin == dmax."""
    return [d, d, SOLIMP_WIDTH_M, 0.5, 2.0]


def hookean_solref(
    k_pad_n_per_m: float,
    tran: float,
    *,
    n_points: int = POINTS_PER_PAD,
    d: float = IMPEDANCE,
    damping_time_s: float = 0.001,
) -> list[float]:
    """Direct-mode solref (-K, -B) making one pad's n contact points a spring k_pad in total."""
    if k_pad_n_per_m <= 0:
        raise ValueError(f"k_pad_n_per_m={k_pad_n_per_m!r} is invalid; expected > 0 N/m")
    if tran <= 0:
        raise ValueError(f"tran={tran!r} is invalid; expected the (> 0) invweight sum")
    stiffness = (k_pad_n_per_m / n_points) * (1.0 - d) * tran
    return [-stiffness, -stiffness * damping_time_s]


def pad_stiffness(k_object_n_per_m: float) -> float:
    """Each of the two pads in series must be 2k for the object between them to act as k."""
    return 2.0 * k_object_n_per_m
