"""Gait period and the left-right mirror used for hidden limbs (and the re-animation)."""

import numpy as np
import pytest

from mjtrack.symmetry import gait_period, joint_pairs, shifted


@pytest.mark.parametrize("period", [23.0, 33.3, 47.5])
def test_gait_period_of_a_periodic_series(period):
    t = np.arange(150)
    x = np.sin(2 * np.pi * t / period) + 0.4 * np.sin(4 * np.pi * t / period + 1.0)
    x += np.random.default_rng(0).normal(0, 0.05, len(t))
    assert gait_period(x, min_lag=10, max_lag=80) == pytest.approx(period, abs=0.3)


def test_no_period_in_a_ramp_or_noise():
    t = np.arange(120.0)
    assert gait_period(t, min_lag=10, max_lag=80) is None
    noise = np.random.default_rng(1).normal(size=120)
    assert gait_period(noise, min_lag=10, max_lag=80) is None
    assert gait_period(np.zeros(100), min_lag=10, max_lag=80) is None


def test_joint_pairs_and_shifted(body_model):
    pairs = joint_pairs(body_model.joint_names, near="right")
    assert ("left_knee", "right_knee") in pairs and len(pairs) == 9
    assert all(f.startswith("left_") for f, _ in pairs)
    series = np.arange(10.0)[:, None] * [1.0, 2.0]
    np.testing.assert_allclose(shifted(series, 2.5), [2.5, 5.0])
    np.testing.assert_allclose(shifted(series, 20), [9.0, 18.0])  # clamped
