"""The tracked optimum (lc_env.tracking.optimum): bisection against a per-candidate scan, the
monotonicity check's fallback, infeasible scenarios, and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from lc_env.profiles import PROFILE_LIMITS
from lc_env.tracking import optimum as tracked
from lc_env.tracking.optimum import tracked_optimal_sx
from lc_env.tracking.simulate import TrackingConfig, track

A_BASE = PROFILE_LIMITS["baseline"]


def _brute_force(v, lo, hi, a, fam, cfg, res):
    """Every candidate of one scenario driven; the first that meets the limit (else S_x,max),
    with the driven peaks of all."""
    n = int(np.ceil((hi - lo) / res))
    cand = np.append(lo + np.arange(n) * res, hi)
    d = track(np.full(cand.size, v), cand, 3.5, fam, cfg)
    meets = d.ok & (d.peak_lateral_accel <= a * (1 + 1e-9))
    first = int(np.argmax(meets)) if meets.any() else cand.size - 1
    return cand, first, d.peak_lateral_accel, bool(meets.any())


@pytest.mark.slow
@pytest.mark.parametrize(
    ("fam", "lag", "profile"),
    [("cubic", 0.1, "baseline"), ("quintic", 0.0, "mobility")],
)
def test_bisection_finds_what_a_scan_of_every_candidate_finds(fam, lag, profile):
    cfg = TrackingConfig(controller={"actuator_lag": lag})
    a = PROFILE_LIMITS[profile]
    v = np.array([7.0, 15.0, 15.0, 30.0])  # two scenarios share a lane change (a speed)
    lo = np.array([5.0, 20.0, 35.0, 60.0])
    hi = np.array([50.0, 120.0, 90.0, 150.0])
    got = tracked_optimal_sx(v, lo, hi, a, family=fam, tracking=cfg, resolution=1.0)
    assert got.lane_changes < 0.3 * ((hi - lo) / 1.0 + 1).sum()  # far fewer than a scan
    for i in range(v.size):
        cand, first, peaks, feasible = _brute_force(v[i], lo[i], hi[i], a, fam, cfg, 1.0)
        assert got.feasible[i] == feasible
        if got.sx[i] != cand[first]:  # only a candidate at the limit to 1e-9 may differ
            j = int(np.flatnonzero(cand == got.sx[i])[0])
            assert abs(peaks[min(j, first)] / a - 1.0) < 1e-6, (i, got.sx[i], cand[first])
        assert got.driven_peak_lateral_accel[i] == pytest.approx(peaks[first], rel=1e-9)
        # The scan is monotone here: false, then true for good.
        meets = peaks <= a * (1 + 1e-9)
        assert meets[first:].all() or not feasible
    assert not got.scanned.any()


def test_a_range_too_short_for_the_limit_gives_sx_max_flagged():
    got = tracked_optimal_sx([30.0], [5.0], [40.0], A_BASE, family="quintic", resolution=1.0)
    assert not got.feasible[0] and got.sx[0] == 40.0
    assert got.driven_peak_lateral_accel[0] > A_BASE
    assert got.lane_changes <= 1 + 4 + 1 and got.sx.shape == (1,)  # S_x,max, checks, figures


def test_a_non_monotone_scenario_falls_back_to_a_scan(monkeypatch):
    # A made-up driver under which S_x of 11-14 m meets the limit, 15-49 m do not, and 50 m on
    # do: the bisection brackets 50 m, a check lands on 11-14 m, and the scan of each scenario
    # (they share one lane change) finds 11 m, or none in a range that ends at 9 m.
    def drive(self, rows, sx):
        self.count += rows.size
        meets = ((sx >= 11.0 - 1e-9) & (sx <= 14.0 + 1e-9)) | (sx >= 50.0 - 1e-9)
        return meets, np.where(meets, 1.0, 2.0), sx / 20.0

    monkeypatch.setattr(tracked._Driver, "drive", drive)
    got = tracked_optimal_sx(20.0, 5.0, [100.0, 45.0, 9.0], A_BASE, resolution=1.0, checks=8)
    assert list(got.sx) == [11.0, 11.0, 9.0]
    assert got.scanned.all() and list(got.feasible) == [True, True, False]
    assert got.driven_duration[0] == pytest.approx(11.0 / 20.0)
    no_check = tracked_optimal_sx([20.0], 5.0, 100.0, A_BASE, resolution=1.0, checks=0)
    assert no_check.sx[0] == 50.0 and not no_check.scanned[0]
    # Unseen by the checks, a candidate the bracket says fails but that meets is no harm; one it
    # says meets but that fails is caught by driving it: here the range [5, 9] m with S_x,max
    # meeting (the drive says so) although the bracket over all the lane change's ranges says no.
    alone = tracked_optimal_sx([20.0, 20.0], [5.0, 5.0], [45.0, 13.0], A_BASE, resolution=1.0,
                               checks=0)  # fmt: skip
    assert list(alone.sx) == [45.0, 11.0] and list(alone.scanned) == [False, True]


def test_bad_input_is_refused_by_name():
    with pytest.raises(ValueError, match="tracking"):
        tracked_optimal_sx(20.0, 5.0, 100.0, A_BASE, tracking=None)
    with pytest.raises(ValueError, match="tracking"):
        tracked_optimal_sx(20.0, 5.0, 100.0, A_BASE, tracking="mb")
    with pytest.raises(ValueError, match="resolution"):
        tracked_optimal_sx(20.0, 5.0, 100.0, A_BASE, resolution=0.0)
    with pytest.raises(ValueError, match="checks"):
        tracked_optimal_sx(20.0, 5.0, 100.0, A_BASE, checks=-1)
    with pytest.raises(ValueError, match="sx_min"):
        tracked_optimal_sx(20.0, 100.0, 5.0, A_BASE)
    with pytest.raises(ValueError, match="speed"):
        tracked_optimal_sx(float("nan"), 5.0, 100.0, A_BASE)
    with pytest.raises(ValueError, match="MAX_CANDIDATES"):
        tracked_optimal_sx(20.0, 5.0, 250.0, A_BASE, resolution=1e-6)
    with pytest.raises(ValueError, match="family"):
        tracked_optimal_sx(20.0, 5.0, 100.0, A_BASE, family="septic")
