import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lc_env.profiles import PROFILE_LIMITS, profile_limit
from lc_env.trajectory import duration, peak_lateral_accel
from planner.oracle import exhaustive_search, optimal_sx, optimal_sx_with_feasibility


def random_scenarios(n, seed):
    rng = np.random.default_rng(seed)
    speed = rng.uniform(20, 120, n) / 3.6
    pair = np.sort(rng.uniform(5, 250, (n, 2)), axis=1)
    pair[:, 1] += 1e-3  # strictly ordered
    return speed, pair[:, 0], pair[:, 1]


@pytest.mark.parametrize("profile", list(PROFILE_LIMITS))
def test_closed_form_agrees_with_exhaustive_search(profile):
    speed, lo, hi = random_scenarios(3000, seed=1)
    a = profile_limit(profile)
    exact, ok = optimal_sx_with_feasibility(speed, lo, hi, a)
    searched, ok_s = exhaustive_search(speed, lo, hi, a, resolution=0.1)
    assert np.array_equal(ok, ok_s)
    diff = searched - exact
    assert diff.min() >= -1e-9 and diff.max() <= 0.1 + 1e-9
    assert (~ok).any() and ok.any()  # both kinds of scenario are exercised
    assert np.array_equal(searched[~ok], hi[~ok]) and np.array_equal(exact[~ok], hi[~ok])


@settings(max_examples=150, deadline=None)
@given(
    v=st.floats(20 / 3.6, 120 / 3.6),
    lo=st.floats(5, 245),
    width=st.floats(0.5, 245),
    a=st.sampled_from(sorted(PROFILE_LIMITS.values())),
    res=st.sampled_from([0.05, 0.1, 0.5]),
)
def test_oracle_is_optimal_over_candidates(v, lo, width, a, res):
    hi = min(lo + width, 250.0)
    if hi <= lo:
        return
    sx, ok = optimal_sx_with_feasibility(v, lo, hi, a)
    sx_s, ok_s = exhaustive_search(v, lo, hi, a, resolution=res)
    assert bool(ok) == bool(ok_s)
    assert lo <= sx <= hi
    assert 0 <= sx_s - sx <= res + 1e-9
    cand = np.append(np.arange(lo, hi, res), hi)
    meets = peak_lateral_accel(cand, v) <= a * (1 + 1e-9)
    if ok:
        # the oracle meets the limit and is no slower than any candidate that meets it
        assert peak_lateral_accel(sx, v) <= a * (1 + 1e-9)
        assert duration(sx, v) <= duration(cand[meets], v).min() + 1e-12
    else:
        assert not meets.any() and sx == hi


def test_vectorised_and_scalar_agree():
    speed, lo, hi = random_scenarios(50, seed=2)
    batch = optimal_sx(speed, lo, hi, 1.2)
    single = [float(optimal_sx(v, a, b, 1.2)) for v, a, b in zip(speed, lo, hi)]
    assert np.array_equal(batch, single)


def test_representative_case():
    v = 97.40 / 3.6
    sx = optimal_sx(v, 67.66, 239.04, profile_limit("baseline"))
    assert sx == pytest.approx(v * np.sqrt(6 * 3.5 / (0.12 * 9.81)))


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(speed=0.0, sx_min=5, sx_max=10, a_lim=1), "speed"),
        (dict(speed=np.nan, sx_min=5, sx_max=10, a_lim=1), "speed"),
        (dict(speed=10, sx_min=10, sx_max=10, a_lim=1), "sx_min"),
        (dict(speed=10, sx_min=-1, sx_max=10, a_lim=1), "sx_min"),
        (dict(speed=10, sx_min=5, sx_max=np.inf, a_lim=1), "sx_max"),
        (dict(speed=10, sx_min=5, sx_max=10, a_lim=0), "a_lim"),
        (dict(speed=10, sx_min=5, sx_max=10, a_lim=1, sy=0), "sy"),
    ],
)
def test_bad_input(kwargs, name):
    with pytest.raises(ValueError, match=name):
        optimal_sx(**kwargs)
    with pytest.raises(ValueError, match=name):
        exhaustive_search(**kwargs)


def test_unknown_profile_lists_valid_ones():
    with pytest.raises(ValueError, match="baseline, comfort, mobility"):
        profile_limit("sporty")
    with pytest.raises(ValueError, match=r"or a limit in \[0.01, 100\] m/s², got -1.0"):
        profile_limit(-1.0)
    with pytest.raises(ValueError, match=r"or a limit in \[0.01, 100\] m/s², got 1e\+300"):
        profile_limit(1e300)
