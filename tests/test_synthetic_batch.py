"""The vectorised synthetic source (lc_env.scenarios.synthetic.sample_synthetic_batch)."""

import numpy as np
import pytest
from scipy.stats import ks_2samp

from lc_env.profiles import PROFILE_LIMITS
from lc_env.scenarios.synthetic import SX_BOUNDS, sample_synthetic, sample_synthetic_batch
from planner.oracle import optimal_sx_with_feasibility
from planner.personalization.synthetic import synthetic_driver, synthetic_scenarios

A_MOB = PROFILE_LIMITS["mobility"]


def test_same_distribution_as_the_per_episode_sampler():
    batch = sample_synthetic_batch(3000, seed=1)
    rng = np.random.default_rng(2)
    seq = np.array(
        [(s.speed, s.sx_min, s.sx_max) for s in (sample_synthetic(rng) for _ in range(3000))]
    )
    for j in range(3):
        assert ks_2samp(batch[:, j], seq[:, j]).pvalue > 1e-3, j


@pytest.mark.parametrize("lane_width", [2.5, 3.5, 6.0])
def test_acceptance_rule_uses_the_lane_width(lane_width):
    X = sample_synthetic_batch(2000, seed=3, lane_width=lane_width, speed_range_kmh=(60, 120))
    assert X.shape == (2000, 3) and X.dtype == np.float64
    assert (X[:, 0] >= 60 / 3.6).all() and (X[:, 0] <= 120 / 3.6).all()
    assert (X[:, 1] >= SX_BOUNDS[0]).all() and (X[:, 1] < X[:, 2]).all()
    assert (X[:, 2] <= SX_BOUNDS[1]).all()
    _, ok = optimal_sx_with_feasibility(X[:, 0], X[:, 1], X[:, 2], A_MOB, lane_width)
    assert ok.all()
    if lane_width == 2.5:  # a wider lane would have refused some of these
        _, ok6 = optimal_sx_with_feasibility(X[:, 0], X[:, 1], X[:, 2], A_MOB, 6.0)
        assert (~ok6).any()


def test_synthetic_driver_passes_its_lane_width_to_the_scenarios():
    rec = synthetic_driver(500, lane_width=6.0, seed=0)
    _, ok = optimal_sx_with_feasibility(rec.X[:, 0], rec.X[:, 1], rec.X[:, 2], A_MOB, 6.0)
    assert ok.all()
    assert np.array_equal(rec.X, synthetic_scenarios(500, (80.0, 120.0), 0, 6.0))
    assert not np.array_equal(rec.X, synthetic_driver(500, seed=0).X)


def test_seeded_and_refusals():
    assert np.array_equal(sample_synthetic_batch(50, 7), sample_synthetic_batch(50, 7))
    assert not np.array_equal(sample_synthetic_batch(50, 7), sample_synthetic_batch(50, 8))
    with pytest.raises(ValueError, match="n must be"):
        sample_synthetic_batch(0)
    with pytest.raises(ValueError, match="speed_range_kmh"):
        sample_synthetic_batch(5, speed_range_kmh=(120, 20))
    with pytest.raises(ValueError, match="lane_width"):
        sample_synthetic_batch(5, lane_width=-1)
    with pytest.raises(ValueError, match="0.30 g"):  # sqrt(6 · 10 · 97² / 2.943) m > 250 m
        sample_synthetic_batch(5, lane_width=10.0, speed_range_kmh=(340, 360))
    with pytest.raises(ValueError, match=r"lane_width must be in \[1, 10\] m, got 10000.0"):
        sample_synthetic_batch(5, lane_width=1e4)


def test_the_speed_band_and_the_count_stay_within_the_bounds():
    X = sample_synthetic_batch(50, 0, speed_range_kmh=(3.6, 360.0))  # the whole SPEED bound
    assert (X[:, 0] >= 1.0).all() and (X[:, 0] <= 100.0).all()
    with pytest.raises(ValueError, match=r"speed_range_kmh must be .*3.6 <= low <= high <= 360"):
        sample_synthetic_batch(5, speed_range_kmh=(1e300, 1e308))
    with pytest.raises(ValueError, match=r"n must be an integer in \[1, 10000000\]"):
        sample_synthetic_batch(10**9)
