import numpy as np
import pytest

from lc_env.gap_acceptance import (
    GapAcceptanceConfig,
    SurroundingVehicles,
    candidate_feasibility,
    clearance_along,
    feasible_range,
    inverse_progress,
    predicted_collision,
)

CFG = GapAcceptanceConfig()
SY = 3.5


def _veh(x, y, speed, length=5.0, width=2.0):
    n = len(x)
    return SurroundingVehicles(
        np.asarray(x, float),
        np.asarray(y, float),
        np.asarray(speed, float),
        np.full(n, length),
        np.full(n, width),
    )


def _sampled_conflicts(sx, speed, others, sy, cfg, eps, dt=0.002):
    """Brute-force reference: sample time densely, with every threshold moved by ``eps``
    (eps > 0 loosens, eps < 0 tightens). Returns bool (K,)."""
    out = np.zeros(len(sx), dtype=bool)
    half_w = 0.5 * (cfg.ego_width + others.width) + cfg.lateral_margin + eps
    half_len = 0.5 * (cfg.ego_length + others.length)
    r_ahead = half_len + cfg.min_gap + cfg.time_headway * speed + eps
    r_behind = half_len + cfg.min_gap + cfg.time_headway * np.maximum(others.speed, 0) + eps
    for k, s in enumerate(sx):
        t = np.arange(0.0, s / speed + cfg.post_horizon + dt, dt)
        u = np.clip(speed * t / s, 0, 1)
        y_e = sy * u**2 * (3 - 2 * u)
        lat = np.abs(y_e[:, None] - others.y[None, :]) < half_w
        d = others.x[None, :] + (others.speed[None, :] - speed) * t[:, None]
        lon = (d > -r_behind) & (d < r_ahead)
        out[k] = (lat & lon).any()
    return out


def _random_traffic(rng, speed):
    n = int(rng.integers(1, 7))
    lane = rng.integers(0, 2, n)
    return _veh(
        rng.uniform(-80, 120, n),
        lane * SY + rng.normal(0, 0.3, n),
        speed * rng.uniform(0.7, 1.3, n),
    )


@pytest.mark.parametrize("seed", range(6))
def test_closed_form_matches_dense_time_sampling(seed):
    # Exactness: wherever the brute force is unambiguous (same answer with all thresholds
    # tightened and loosened by 5 cm), the closed form agrees with it.
    rng = np.random.default_rng(seed)
    eps = 0.05
    checked = 0
    for _ in range(5):
        speed = rng.uniform(20, 120) / 3.6
        others = _random_traffic(rng, speed)
        sx = np.sort(rng.uniform(5, 250, 25))
        exact = ~candidate_feasibility(speed, others, SY, sx, CFG)
        inner = _sampled_conflicts(sx, speed, others, SY, CFG, -eps)
        outer = _sampled_conflicts(sx, speed, others, SY, CFG, +eps)
        assert (exact[inner]).all(), "a conflict found by sampling was missed"
        assert (~exact[~outer]).all(), "a conflict reported that sampling cannot find"
        checked += int((inner == outer).sum())
    assert checked > 50


def test_no_traffic_gives_the_full_range():
    fr = feasible_range(25.0, SurroundingVehicles.empty(), SY)
    assert fr.feasible and (fr.sx_min, fr.sx_max) == (5.0, 250.0)
    assert fr.mask.all() and fr.candidates[0] == 5.0 and fr.candidates[-1] == 250.0


def test_far_vehicles_do_not_matter():
    fr = feasible_range(25.0, _veh([5000.0, -5000.0], [0.0, SY], [25.0, 25.0]), SY)
    assert (fr.sx_min, fr.sx_max) == (5.0, 250.0)


def test_slower_leader_in_the_current_lane_bounds_sx_max():
    V, vj, d0 = 30.0, 22.0, 40.0
    fr = feasible_range(V, _veh([d0], [0.0], [vj]), SY)
    # The ego leaves the leader's lateral band when y_e = (W_e + W_j)/2 = 2 m; before that the
    # gap must stay above s0 + h V: centre distance > 5 + 2 + 0.5 V.
    r_ahead = 5.0 + CFG.min_gap + CFG.time_headway * V
    t_violate = (d0 - r_ahead) / (V - vj)
    u_out = float(inverse_progress(2.0 / SY))
    bound = t_violate * V / u_out
    assert fr.sx_min == 5.0 and bound < 240
    assert bound - CFG.resolution <= fr.sx_max <= bound


def test_faster_follower_in_the_target_lane_bounds_sx_max():
    V, vj, d0 = 25.0, 32.0, -80.0
    fr = feasible_range(V, _veh([d0], [SY], [vj]), SY)
    # Overlap with the target lane lasts until T + post_horizon; the follower closes in.
    r_behind = 5.0 + CFG.min_gap + CFG.time_headway * vj
    t_violate = (-r_behind - d0) / (vj - V)
    bound = V * (t_violate - CFG.post_horizon)
    assert fr.sx_min == 5.0
    assert bound - CFG.resolution <= fr.sx_max <= bound


def test_slower_close_follower_in_the_target_lane_bounds_sx_min():
    V, vj, d0 = 30.0, 24.0, -12.0
    fr = feasible_range(V, _veh([d0], [SY], [vj]), SY)
    r_behind = 5.0 + CFG.min_gap + CFG.time_headway * vj
    t_clear = (d0 + r_behind) / (V - vj)  # the gap becomes safe after this time
    u_in = float(inverse_progress((SY - 2.0) / SY))
    bound = V * t_clear / u_in
    assert bound <= fr.sx_min <= bound + CFG.resolution
    assert fr.sx_max == 250.0


def test_too_close_leader_makes_every_candidate_infeasible():
    fr = feasible_range(30.0, _veh([10.0], [0.0], [30.0]), SY)
    assert not fr.feasible and np.isnan(fr.sx_min) and np.isnan(fr.sx_max) and not fr.mask.any()


def test_mirror_symmetry():
    rng = np.random.default_rng(7)
    for _ in range(10):
        speed = rng.uniform(6, 33)
        o = _random_traffic(rng, speed)
        mirrored = SurroundingVehicles(o.x, -o.y, o.speed, o.length, o.width)
        a = feasible_range(speed, o, SY)
        b = feasible_range(speed, mirrored, -SY)
        np.testing.assert_array_equal(a.mask, b.mask)


def test_range_is_the_longest_feasible_run():
    rng = np.random.default_rng(8)
    seen = 0
    for _ in range(40):
        speed = rng.uniform(6, 33)
        fr = feasible_range(speed, _random_traffic(rng, speed), SY)
        if not fr.feasible:
            continue
        seen += 1
        i, j = np.searchsorted(fr.candidates, [fr.sx_min, fr.sx_max])
        assert fr.mask[i : j + 1].all()
        assert i == 0 or not fr.mask[i - 1]
        assert j == fr.mask.size - 1 or not fr.mask[j + 1]
        runs = np.diff(np.concatenate([[0], fr.mask.astype(int), [0]]))
        widths = (np.flatnonzero(runs == -1) - 1) - np.flatnonzero(runs == 1)
        assert (j - i) == widths.max()
        assert fr.sx_max - fr.sx_min >= CFG.min_width
    assert seen > 10


def test_feasible_candidates_keep_a_safe_clearance_and_do_not_collide():
    rng = np.random.default_rng(9)
    checked = 0
    for _ in range(15):
        speed = rng.uniform(6, 33)
        o = _random_traffic(rng, speed)
        fr = feasible_range(speed, o, SY)
        for sx in fr.candidates[fr.mask][::25]:
            gap, ttc = clearance_along(sx, speed, o, SY)
            assert gap >= CFG.min_gap - 1e-9
            assert ttc > 0
            assert not predicted_collision(sx, speed, o, SY)
            checked += 1
    assert checked > 20


def test_predicted_collision_is_footprint_overlap():
    # Same lane, same speed, centres 4 m apart: the 5 m cars overlap from t = 0.
    assert predicted_collision(50.0, 20.0, _veh([4.0], [0.0], [20.0]), SY)
    # 6 m apart: 1 m bumper gap, infeasible under the 2 m standstill gap but no collision.
    o = _veh([6.0], [0.0], [20.0])
    assert not predicted_collision(50.0, 20.0, o, SY)
    assert not candidate_feasibility(20.0, o, SY, [50.0])[0]
    gap, ttc = clearance_along(50.0, 20.0, o, SY)
    assert gap == pytest.approx(1.0) and ttc == np.inf


def test_clearance_ttc_of_a_closing_leader():
    # Bumper gap 35 m closing at 10 m/s while the ego is in the leader's band (until
    # t_out = u_out T, T = 2 s): gap(t) = 35 − 10 t and TTC(t) = gap(t) / 10.
    gap, ttc = clearance_along(60.0, 30.0, _veh([40.0], [0.0], [20.0]), SY)
    t_out = float(inverse_progress(2.0 / SY)) * 2.0
    assert gap == pytest.approx(35.0 - 10.0 * t_out, abs=0.5 + 1e-9)  # dt = 0.05 s sampling
    assert ttc == pytest.approx(gap / 10.0)
    # A long lane change stays behind the leader until it is hit: negative gap, TTC 0.
    gap, ttc = clearance_along(200.0, 30.0, _veh([40.0], [0.0], [20.0]), SY)
    assert gap < 0 and ttc == 0.0
    assert predicted_collision(200.0, 30.0, _veh([40.0], [0.0], [20.0]), SY)


def test_inverse_progress_inverts_h():
    c = np.linspace(0, 1, 101)
    u = inverse_progress(c)
    np.testing.assert_allclose(3 * u**2 - 2 * u**3, c, atol=1e-12)
    assert (
        (np.diff(u) > 0).all() and u[0] == pytest.approx(0, abs=1e-12) and u[-1] == pytest.approx(1)
    )


@pytest.mark.parametrize(
    ("kw", "msg"),
    [
        ({"ego_length": 0}, "ego_length"),
        ({"min_gap": -1}, "min_gap"),
        ({"time_headway": float("nan")}, "time_headway"),
        ({"sx_bounds": (10.0, 5.0)}, "sx_bounds"),
        ({"sx_bounds": (5.0, 100.0, 200.0)}, "sx_bounds"),
        ({"resolution": 0}, "resolution"),
    ],
)
def test_config_validation(kw, msg):
    with pytest.raises(ValueError, match=msg):
        GapAcceptanceConfig(**kw)


def test_vehicle_validation_and_input_errors():
    with pytest.raises(ValueError, match="shape"):
        SurroundingVehicles(np.zeros(2), np.zeros(3), np.zeros(2), np.ones(2), np.ones(2))
    with pytest.raises(ValueError, match="length and width"):
        SurroundingVehicles(np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1), np.ones(1))
    with pytest.raises(ValueError, match="x must be finite"):
        SurroundingVehicles(np.array([np.nan]), np.zeros(1), np.zeros(1), np.ones(1), np.ones(1))
    with pytest.raises(ValueError, match="speed"):
        feasible_range(0.0, SurroundingVehicles.empty(), SY)
    with pytest.raises(ValueError, match=r"\|sy\| must be in \[1, 10\] m \(signed\), got 0.0"):
        feasible_range(20.0, SurroundingVehicles.empty(), 0.0)
    with pytest.raises(ValueError, match=r"\|sy\| must be in \[1, 10\] m \(signed\), got -1e\+308"):
        feasible_range(20.0, SurroundingVehicles.empty(), -1e308)
    assert feasible_range(20.0, SurroundingVehicles.empty(), -SY).sx_max > 0  # to the right


def test_a_prediction_step_too_fine_is_refused():
    from lc_env.gap_acceptance import clearance_along

    with pytest.raises(ValueError, match="dt=1e-300 s gives more than MAX_SAMPLES"):
        clearance_along(100.0, 20.0, SurroundingVehicles.empty(), SY, dt=1e-300)


def test_runs_that_do_not_reach_min_sx_max_are_ignored(monkeypatch):
    import lc_env.gap_acceptance as ga

    cfg = ga.GapAcceptanceConfig()
    cand = cfg.candidates()
    # Two feasible runs: [5, 60] m (the longest) and [100, 140] m.
    mask = ((cand >= 5) & (cand <= 60)) | ((cand >= 100) & (cand <= 140))
    monkeypatch.setattr(ga, "candidate_feasibility", lambda *a, **k: mask)
    veh = ga.SurroundingVehicles.empty()
    r = ga.feasible_range(25.0, veh, 3.5, cfg)
    assert (r.sx_min, r.sx_max) == (5.0, 60.0)
    r = ga.feasible_range(25.0, veh, 3.5, cfg, min_sx_max=80.0)
    assert (r.sx_min, r.sx_max) == (100.0, 140.0)
    assert not ga.feasible_range(25.0, veh, 3.5, cfg, min_sx_max=141.0).feasible


def test_highway_scenarios_let_the_most_permissive_profile_be_met():
    from lc_env.env import LaneChangeEnv
    from lc_env.profiles import PROFILE_LIMITS

    env = LaneChangeEnv(traffic="highway")
    k = np.sqrt(6 * 3.5 / max(PROFILE_LIMITS.values()))
    for seed in range(25):
        env.reset(seed=seed)
        sc = env.scenario
        assert sc.sx_max >= sc.speed * k - 1e-9
