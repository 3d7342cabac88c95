"""ContactDetector on synthetic effort traces (paper 3.1)."""

import pytest

from lerobot_dsgrasp.control import ContactDetector


def feed(detector, efforts, gaps=None):
    gaps = gaps or [0.05 - 1e-4 * i for i in range(len(efforts))]
    return [detector.update(g, e) for g, e in zip(gaps, efforts, strict=True)]


def test_baseline_is_mean_of_warmup_and_detection_disarmed():
    det = ContactDetector(threshold=1.0, n_warm=10, n_persist=3)
    warm = [0.0, 2.0] * 5  # mean 1.0; the 2.0 samples are above threshold of a 0 baseline
    assert not any(feed(det, warm))
    assert det.i0 == pytest.approx(1.0)
    assert det.run == 0


def test_spikes_shorter_than_persistence_do_not_latch():
    det = ContactDetector(threshold=1.0, n_warm=10, n_persist=3)
    trace = [0.0] * 10 + [5.0, 5.0, 0.0, 5.0, 0.0, 5.0, 5.0, 0.2]
    assert not any(feed(det, trace))
    assert det.latch_tick is None


def test_latch_tick_xc_ic_exact():
    det = ContactDetector(threshold=1.0, n_warm=10, n_persist=3)
    trace = [0.0] * 10 + [0.5, 1.0, 1.5, 2.0, 3.0]
    gaps = [0.05 - 1e-3 * i for i in range(len(trace))]
    latched = feed(det, trace, gaps)
    # crossings at ticks 11, 12, 13 (>= threshold counts) -> latch at tick 13
    assert latched.index(True) == 13
    assert det.latch_tick == 13
    assert det.x_c == pytest.approx(gaps[13])
    assert det.i_c == pytest.approx(2.0)


def test_equal_to_threshold_counts_as_crossing():
    det = ContactDetector(threshold=1.0, n_warm=1, n_persist=1)
    det.update(0.05, 0.0)
    assert det.update(0.049, 1.0)


def test_reset_rearms():
    det = ContactDetector(threshold=1.0, n_warm=2, n_persist=1)
    feed(det, [0.0, 0.0, 3.0])
    assert det.latched
    det.reset()
    assert not det.latched and det.i0 is None and det.x_c is None


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"threshold": 0.0}, "detector.threshold"),
        ({"threshold": float("nan")}, "detector.threshold"),
        ({"threshold": 1.0, "n_persist": 0}, "detector.n_persist"),
        ({"threshold": 1.0, "n_warm": 0}, "detector.n_warm"),
        ({"threshold": 1.0, "n_warm": 2.5}, "detector.n_warm"),
    ],
)
def test_bad_detector_arguments_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        ContactDetector(**kwargs)


def test_warmup_noise_sigma_is_the_sample_std():
    det = ContactDetector(threshold=1.0, n_warm=4, n_persist=3)
    feed(det, [1.0, 2.0, 3.0, 4.0])
    assert det.i0 == pytest.approx(2.5)
    assert det.sigma == pytest.approx((5.0 / 3.0) ** 0.5)  # ddof = 1
    single = ContactDetector(threshold=1.0, n_warm=1)
    feed(single, [7.0])
    assert single.sigma == 0.0
