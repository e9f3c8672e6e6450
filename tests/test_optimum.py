"""One optimum for oracle, scoring and environment (lc_env.optimum)."""

import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import planner.oracle as oracle
from lc_env import optimum
from lc_env.env import LaneChangeEnv
from lc_env.profiles import PROFILE_LIMITS
from lc_env.scoring import score, score_one
from lc_env.trajectory import (
    duration,
    interior_jerk_magnitude,
    lane_change_figures_one,
    lateral_jerk,
    peak_lateral_accel,
)


def _scenarios(n, seed):
    rng = np.random.default_rng(seed)
    speed = rng.uniform(20, 120, n) / 3.6
    pair = np.sort(rng.uniform(5, 250, (n, 2)), axis=1)
    pair[:, 1] += 1e-3
    return speed, pair[:, 0], pair[:, 1]


def test_planner_oracle_reexports_the_lc_env_optimum():
    assert oracle.optimal_sx is optimum.optimal_sx
    assert oracle.optimal_sx_with_feasibility is optimum.optimal_sx_with_feasibility


@settings(max_examples=200, deadline=None)
@given(
    v=st.floats(20 / 3.6, 120 / 3.6),
    lo=st.floats(5, 245),
    width=st.floats(1e-3, 245),
    a=st.one_of(st.sampled_from(sorted(PROFILE_LIMITS.values())), st.floats(0.05, 10)),
    sy=st.floats(2.0, 5.0),
)
def test_scalar_fast_path_gives_the_same_bits(v, lo, width, a, sy):
    hi = lo + width
    sx_v, ok_v = optimum.optimal_sx_with_feasibility(v, lo, hi, a, sy)
    sx_s, ok_s = optimum.optimal_sx_one(v, lo, hi, a, sy)
    assert float(sx_v) == sx_s and bool(ok_v) == ok_s
    assert isinstance(sx_s, float) and isinstance(ok_s, bool)


@pytest.mark.parametrize("profile", list(PROFILE_LIMITS))
def test_score_score_one_and_env_report_the_optimum(profile):
    a = PROFILE_LIMITS[profile]
    speed, lo, hi = _scenarios(300, seed=5)
    sx_star, ok = optimum.optimal_sx_with_feasibility(speed, lo, hi, a, 3.2)
    assert ok.any() and (~ok).any()
    s = score(lo, speed, lo, hi, a, 3.2)
    assert np.array_equal(s.sx_star, sx_star) and np.array_equal(s.limit_reachable, ok)
    env = LaneChangeEnv(traffic="synthetic", profile=profile, lane_width=3.2)
    for i in range(0, 300, 7):
        one = score_one(float(lo[i]), float(speed[i]), float(lo[i]), float(hi[i]), a, 3.2)
        assert (one["sx_star"], one["limit_reachable"]) == (sx_star[i], ok[i])
        scen = [float(speed[i]), float(lo[i]), float(hi[i])]
        if env.observation_space.contains(np.array(scen, dtype=np.float32)):
            _, info = env.reset(options={"scenario": scen})
            assert (info["sx_star"], info["limit_reachable"]) == (sx_star[i], ok[i])


def test_scoring_figures_are_the_trajectory_modules():
    speed, lo, hi = _scenarios(200, seed=6)
    sx = 0.5 * (lo + hi)
    s = score(sx, speed, lo, hi, 1.0, 3.7)
    assert np.array_equal(s.duration, duration(sx, speed, 3.7))
    assert np.array_equal(s.peak_lateral_accel, peak_lateral_accel(sx, speed, 3.7))
    assert np.array_equal(s.lateral_jerk, interior_jerk_magnitude(sx, speed, 3.7))
    assert np.array_equal(s.lateral_jerk, np.abs(lateral_jerk(0.3 * sx, sx, speed, 3.7)))
    for i in range(len(sx)):
        T, peak, jerk = lane_change_figures_one(float(sx[i]), float(speed[i]), 3.7)
        assert T == s.duration[i]
        assert peak == pytest.approx(s.peak_lateral_accel[i], rel=4e-16)
        assert jerk == pytest.approx(s.lateral_jerk[i], rel=4e-16)


def test_within_limit_tolerance():
    assert optimum.within_limit(1.0 + 0.5 * optimum.LIMIT_RTOL, 1.0)
    assert not optimum.within_limit(1.0 + 2 * optimum.LIMIT_RTOL, 1.0)
    assert np.array_equal(optimum.within_limit(np.array([0.5, 2.0]), 1.0), [True, False])


def test_exhaustive_search_refuses_huge_candidate_sets_naming_the_arguments():
    with pytest.raises(ValueError, match=r"sx_min=10.0, sx_max=10000.0.*resolution=1e-05"):
        oracle.exhaustive_search(20, 10, 1e4, 1, resolution=1e-5)
    with pytest.raises(ValueError, match=r"sx_max must be in \[1, 10000\] m, got 1000000000.0"):
        oracle.exhaustive_search(20, 10, 1e9, 1)  # beyond lc_env.bounds.LENGTH
    with pytest.raises(ValueError, match="MAX_CANDIDATES"):
        oracle.exhaustive_search([20, 20], [10, 10], [50, 250], 1, resolution=1e-6)


def test_exhaustive_search_in_candidate_blocks_gives_identical_results(monkeypatch):
    speed, lo, hi = _scenarios(120, seed=7)
    whole = oracle.exhaustive_search(speed, lo, hi, 1.1, resolution=0.5)
    monkeypatch.setattr(oracle, "_BLOCK_ELEMENTS", 37)  # many blocks per row, odd split
    blocked = oracle.exhaustive_search(speed, lo, hi, 1.1, resolution=0.5, chunk_size=5)
    assert np.array_equal(whole[0], blocked[0]) and np.array_equal(whole[1], blocked[1])
    assert whole[1].any() and (~whole[1]).any()


def test_exhaustive_search_bounds_memory_on_a_long_range():
    # 10^7 candidates in one scenario (the longest range LENGTH allows, at 1 mm): one row of them
    # would take ~390 MB of temporaries
    # (numpy reports its buffers to tracemalloc); block by block it stays near 100 MB.
    tracemalloc.start()
    try:
        sx, ok = oracle.exhaustive_search(20.0, 10.0, 1e4, 1.0, resolution=1e-3)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 160 * 2**20
    assert bool(ok) and 0 <= float(sx) - float(optimum.optimal_sx(20.0, 10.0, 1e4, 1.0)) <= 1e-3
