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

from dataclasses import dataclass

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


# -- friction settings of the pad-object contact (docs/results.md, "Friction model") -------------
@dataclass(frozen=True)
class ContactSettings:
    """MuJoCo's friction-related options for the grasp scene (all runtime model options).

    MuJoCo's guidance on slip ("Preventing slip" in the modeling chapter, "Softness and slip"
    in the overview): gradual slip is a property of the soft contact model, not of too little
    friction; reduce it with elliptic cones, a large impratio and the Newton solver at a very
    small tolerance, and if that is not enough enable the NoSlip post-processing solver ("a
    small number (1, 2 or 3) is usually sufficient"). The cone is elliptic in every setting.
    """

    name: str
    impratio: float  # frictional-to-normal impedance ratio (MuJoCo default 1)
    noslip_iterations: int  # NoSlip post-processing sweeps (MuJoCo default 0: off)
    solver_tolerance: float  # Newton's early-termination tolerance (MuJoCo default 1e-8)
    # Positive-solref time constant of the friction rows; None: the normal solref's (MuJoCo's
    # default solreffriction "0 0" means "same as solref").
    friction_timeconst_s: float | None

    def friction_solref(self) -> tuple[float, float]:
        if self.friction_timeconst_s is None:
            return (0.0, 0.0)
        return (self.friction_timeconst_s, 1.0)


CONTACT_SETTINGS: dict[str, ContactSettings] = {
    s.name: s
    for s in (
        # the reproduction's scene (docs/results.md, paper section): unchanged
        ContactSettings("paper", 200.0, 0, 1e-8, FRICTION_SOLREF[0]),
        # MuJoCo's guidance followed (docs/results.md, "Friction model"): elliptic cones, a
        # large impratio (50: creep 0.02 mm/s; 200 chatters at pad friction <= 0.6, where the
        # regularised cone's mu / sqrt(impratio) falls below ~0.05), Newton at 1e-10, the
        # stiff friction reference; NoSlip left off (it left 0.7-2.4 mm/s of residual motion)
        ContactSettings("realistic", 50.0, 0, 1e-10, FRICTION_SOLREF[0]),
        # the settings of the sensitivity rows (docs/results.md)
        ContactSettings("mujoco_default", 1.0, 0, 1e-8, None),
        ContactSettings("impratio20", 20.0, 0, 1e-8, None),
        ContactSettings("impratio200_solref", 200.0, 0, 1e-8, None),
        ContactSettings("noslip", 50.0, 2, 1e-10, FRICTION_SOLREF[0]),
    )
}


def get_contact_settings(name: str) -> ContactSettings:
    try:
        return CONTACT_SETTINGS[name]
    except KeyError:
        raise ValueError(
            f"contact={name!r} is invalid; accepted: {' | '.join(CONTACT_SETTINGS)}"
        ) from None
