"""Configuration: validation messages, unit conversion, YAML round trip (draccus)."""

import io
import math

import draccus
import pytest

from lerobot_dsgrasp.control import (
    ControllerConfig,
    DetectorConfig,
    FixedForceController,
    FloorError,
    GraspSpec,
    StiffnessFitConfig,
    StrainController,
)

NAN, INF = float("nan"), float("inf")


@pytest.mark.parametrize(
    "field, value, accepted",
    [
        ("epsilon_pct", 0.0, "(0, 20]"),
        ("epsilon_pct", 25.0, "(0, 20]"),
        ("epsilon_pct", NAN, "(0, 20]"),
        ("diameter_mm", -40.0, "(0, 150]"),
        ("diameter_mm", "big", "'auto'"),
        ("diameter_mm", INF, "(0, 150]"),
        ("k_min_n_per_m", 0.0, "(0, 1e+08]"),
        ("k_max_n_per_m", 1000.0, ">= k_min_n_per_m"),
        ("alpha", -1.0, "(0, 1e+09]"),
        ("v_close_mm_s", 0.0, "(0, 100]"),
        ("v_close_mm_s", 1e12, "(0, 100]"),
        ("v_release_mm_s", -1.0, "[0, 100]"),
        ("v_persist_mm_s", 9.0, "<= v_close"),
        ("kp_mm_s_per_pct", NAN, "(0, 100]"),
        ("timeout_ticks", 0, "integer in [1, 1000000]"),
        ("method", "gentle", "strain, fixed_low, fixed_high"),
    ],
)
def test_bad_controller_config_names_field_value_and_range(field, value, accepted):
    with pytest.raises(ValueError) as err:
        ControllerConfig(**{field: value})
    text = str(err.value)
    assert field in text and repr(value) in text and accepted in text


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: DetectorConfig(n_persist=0), "detector.n_persist"),
        (lambda: DetectorConfig(threshold=INF), "detector.threshold"),
        (lambda: StiffnessFitConfig(min_samples=1), "fit.min_samples"),
        (lambda: GraspSpec(0.3, 0.04, 2000.0), "epsilon"),
        (lambda: GraspSpec(0.01, 0.0, 2000.0), "diameter_m"),
        (lambda: ControllerConfig(method="fixed_low", v_slow_mm_s=6.0), "v_slow_mm_s"),
    ],
)
def test_bad_nested_values_name_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def test_units_convert_once_to_si():
    cfg = ControllerConfig(epsilon_pct=1.5, diameter_mm=40.0, kp_mm_s_per_pct=2.0)
    assert cfg.epsilon == pytest.approx(0.015)
    assert cfg.diameter_m == pytest.approx(0.040)
    assert cfg.kp == pytest.approx(0.2)  # 2 mm/s per % = 0.2 m/s per unit strain
    ctrl = cfg.build()
    assert isinstance(ctrl, StrainController)
    assert ctrl.v_close == pytest.approx(0.004) and ctrl.v_persist == pytest.approx(0.0002)


def test_build_picks_the_method():
    assert isinstance(ControllerConfig(method="fixed_low").build(), FixedForceController)
    high = ControllerConfig(method="fixed_high", f_th_effort=25.0, alpha=33.3).build()
    assert high.f_th == pytest.approx(25.0 / 33.3)
    assert ControllerConfig(method="fixed_low", f_th_effort=25.0).build().f_th == 0.0


def test_below_floor_refused_with_floor_and_speed_named():
    with pytest.raises(FloorError) as err:
        ControllerConfig(epsilon_pct=1.0).build()
    text = str(err.value)
    assert "certified floor 1.22 %" in text and "D = 40 mm" in text
    assert "v_close_mm_s<=" in text and "allow_below_floor" in text
    # the speed it names does reach epsilon
    speed = float(text.split("v_close_mm_s<=")[1].split()[0])
    assert ControllerConfig(epsilon_pct=1.0, v_close_mm_s=speed).build().floor <= 0.01


def test_paper_law_below_its_floor_refused_with_the_paper_formula():
    with pytest.raises(FloorError) as err:
        ControllerConfig.paper_law(epsilon_pct=0.7).build()
    text = str(err.value)
    assert "floor 1.24 %" in text and "v_close_mm_s<=" in text and "allow_below_floor" in text


def test_below_floor_override_warns():
    with pytest.warns(UserWarning, match="floor"):
        ctrl = ControllerConfig(epsilon_pct=0.3, allow_below_floor=True).build()
    assert ctrl.spec.epsilon == pytest.approx(0.003)


def test_slow_persistence_lowers_the_floor_enough_for_a_smaller_epsilon():
    ControllerConfig.paper_law(epsilon_pct=1.0, v_persist_mm_s=1.0).build()  # floor 0.85 %


def test_kp_that_could_overshoot_in_one_tick_is_refused():
    with pytest.raises(ValueError, match="kp"):
        ControllerConfig(kp_mm_s_per_pct=50.0).build()


def test_yaml_round_trip_including_auto_diameter():
    cfg = draccus.parse(
        ControllerConfig,
        args=["--diameter_mm=auto", "--epsilon_pct=2.0", "--detector.threshold=20", "--alpha=33.3"],
    )
    assert cfg.diameter_mm == "auto" and cfg.diameter_m is None
    text = draccus.dump(cfg)
    again = draccus.load(ControllerConfig, io.StringIO(text))
    assert again == cfg
    assert isinstance(again.build(), StrainController)


def test_yaml_numeric_diameter_stays_a_number():
    cfg = draccus.load(ControllerConfig, io.StringIO("diameter_mm: 35\nepsilon_pct: 1.6\n"))
    assert cfg.diameter_mm == 35.0 and not math.isnan(cfg.diameter_m)
