"""Seeded wind and position noise: reproducible, with the statistics they claim."""

from __future__ import annotations

import numpy as np
import pytest

from server.sim.disturbances import PositionNoise, Wind


def test_calm_wind_is_exactly_the_steady_part():
    wind = Wind(4)
    np.testing.assert_array_equal(wind.step(0.005), np.zeros((3, 4)))
    steady = Wind(4, steady_mps=(3.0, -1.0, 0.0))
    air = steady.step(0.005)
    np.testing.assert_array_equal(air, np.broadcast_to([[3.0], [-1.0], [0.0]], (3, 4)))


def test_same_seed_same_gusts_and_different_seed_different_gusts():
    a, b, c = (Wind(5, gust_std_mps=1.5, seed=s) for s in (3, 3, 4))
    for _ in range(10):
        wa, wb, wc = a.step(0.01), b.step(0.01), c.step(0.01)
    np.testing.assert_array_equal(wa, wb)
    assert np.abs(wa - wc).max() > 0.1


@pytest.mark.parametrize("dt", [0.005, 0.05])
def test_gusts_have_the_asked_spread_and_correlation_time_whatever_the_step(dt):
    wind = Wind(400, gust_std_mps=2.0, gust_time_s=1.0, seed=1)
    samples = np.array([wind.step(dt) for _ in range(int(round(20.0 / dt)))])
    assert samples.std() == pytest.approx(2.0, rel=0.05)
    lag = int(round(1.0 / dt))  # one correlation time later the correlation is 1/e
    corr = np.mean(samples[lag:] * samples[:-lag]) / samples.var()
    assert corr == pytest.approx(np.exp(-1.0), abs=0.05)


def test_position_noise_is_seeded_zero_mean_with_the_asked_std():
    a, b = PositionNoise(1000, 0.02, seed=9), PositionNoise(1000, 0.02, seed=9)
    draws = np.array([a.sample() for _ in range(50)])
    np.testing.assert_array_equal(draws[-1], np.array([b.sample() for _ in range(50)])[-1])
    assert draws.shape == (50, 3, 1000)
    assert draws.std() == pytest.approx(0.02, rel=0.02)
    assert abs(draws.mean()) < 0.001
    np.testing.assert_array_equal(PositionNoise(3, 0.0).sample(), 0.0)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="gust standard deviation"):
        Wind(2, gust_std_mps=-1.0)
    with pytest.raises(ValueError, match="correlation time"):
        Wind(2, gust_time_s=0.0)
    with pytest.raises(ValueError, match="noise"):
        PositionNoise(2, -0.1)
