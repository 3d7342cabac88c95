"""A declared size with a tolerance (`diameter_tolerance_mm`, fixed-D mode).

Nobody measures produce to 0.1 mm (the real robot declares 1 mm by default; the control
core's default is 0, exact, for objects a plant or a scene built). Without a tolerance an
object 0.5 mm smaller than its declared D never latched before the net (NO_LATCH in every
close) and one 0.5 mm larger latched wider than D and ended its push in PUSH_FORCE. With it
the floor, the budget and the net cover D - tolerance and the latch-gap check D + tolerance:
an object inside is grasped below epsilon, one outside gets a fault whose line names the
declared sizes.
"""

import collections
import re

import pytest

from lerobot_dsgrasp.control import ControllerConfig, FaultCode
from lerobot_dsgrasp.gripper.config import hardware_control_defaults
from lerobot_dsgrasp.studies.guard_cues import size_close as close

D, EPS = 0.035, 1.45


def outcomes(cfg, d_true, n=20, k=2000.0):
    codes, peak = collections.Counter(), 0.0
    for seed in range(n):
        s, p = close(cfg, d_true, seed, k)
        codes["grasped" if s.committed and s.fault_code == FaultCode.NONE else s.fault_code] += 1
        peak = max(peak, p)
    return codes, peak


def cfg(**kw):
    return ControllerConfig(
        **{"epsilon_pct": EPS, "diameter_mm": 35.0, "diameter_tolerance_mm": 1.0, **kw}
    )


def test_an_object_half_a_millimetre_smaller_than_declared_is_grasped():
    exact = ControllerConfig(epsilon_pct=EPS, diameter_mm=35.0)  # exact: the core's default
    assert outcomes(exact, D - 0.5e-3)[0] == {FaultCode.NO_LATCH: 20}  # the code before
    codes, peak = outcomes(cfg(), D - 0.5e-3)
    assert codes == {"grasped": 20} and peak <= EPS / 100


@pytest.mark.parametrize("k", [2000.0, 10000.0])
@pytest.mark.parametrize("off_mm", [-1.0, -0.5, 0.5, 1.0])
def test_every_object_within_the_tolerance_is_grasped_below_epsilon(off_mm, k):
    codes, peak = outcomes(cfg(), D + off_mm * 1e-3, 8, k)
    assert codes == {"grasped": 8} and peak <= EPS / 100


def test_an_object_outside_the_tolerance_gets_a_fault_naming_the_declared_sizes():
    s, peak = close(cfg(), D - 1.5e-3, 0)  # smaller: the net comes before it
    assert s.aborted and s.fault_code == FaultCode.NO_LATCH and peak <= EPS / 100
    assert "the declared sizes 34-36 mm" in s.fault_detail
    s, peak = close(cfg(), D + 1.5e-3, 0)  # larger: a push whose bound runs out wide
    assert s.aborted and s.fault_code == FaultCode.PUSH_FORCE and peak <= EPS / 100
    # the line names where the jaw was (the object's 36.5 mm less the push's compression)
    assert "34-36 mm" in s.fault_detail and re.search(r"jaw at 36\.\d\d mm", s.fault_detail)
    s, _ = close(cfg(v_push_mm_s=None), D + 1.5e-3, 0)  # without a push: the wide latch itself
    assert s.fault_code == FaultCode.LATCH_GAP and f"{s.x_c * 1e3:.2f} mm" in s.fault_detail
    assert "34-36 mm" in s.fault_detail


def test_the_floor_and_the_net_are_those_of_the_smallest_declared_size():
    tol = cfg(epsilon_pct=2.0).build()
    small = ControllerConfig(epsilon_pct=2.0, diameter_mm=34.0).build()
    assert tol.floor == pytest.approx(small.floor)
    assert tol.guard.limit() == pytest.approx(small.guard.limit())
    # the same as auto mode over [D - t, D + t] for the floor
    auto = ControllerConfig(epsilon_pct=2.0, diameter_mm="auto", min_diameter_mm=34.0)
    assert tol.floor == pytest.approx(auto.build().floor)
    # the real robot's default: a size measured by hand, 1 mm
    assert hardware_control_defaults().diameter_tolerance_mm == 1.0


@pytest.mark.parametrize("bad", [-0.1, 17.6, float("nan")])
def test_a_tolerance_outside_zero_to_half_the_size_is_refused(bad):
    with pytest.raises(ValueError, match=r"diameter_tolerance_mm=.* is invalid: expected") as e:
        ControllerConfig(diameter_mm=35.0, diameter_tolerance_mm=bad)
    assert "at most half of diameter_mm=35" in str(e.value)


def test_auto_mode_takes_its_range_and_leaves_the_tolerance_unused():
    auto = ControllerConfig(diameter_mm="auto", diameter_tolerance_mm=1.0, epsilon_pct=2.0)
    plain = ControllerConfig(diameter_mm="auto", epsilon_pct=2.0)
    assert (
        auto.build().floor == plain.build().floor and auto.net_tolerance_m == plain.net_tolerance_m
    )
    with pytest.raises(ValueError, match="diameter_tolerance_mm=-1 is invalid"):
        ControllerConfig(diameter_mm="auto", diameter_tolerance_mm=-1)
