import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("highway_env")

from highway_env.road.lane import StraightLane  # noqa: E402
from highway_env.road.road import Road, RoadNetwork  # noqa: E402
from highway_env.vehicle.behavior import IDMVehicle  # noqa: E402
from highway_env.vehicle.kinematics import Vehicle  # noqa: E402

from lc_env.gap_acceptance import GapAcceptanceConfig, SurroundingVehicles, feasible_range  # noqa: E402
from lc_env.scenarios.base import Scenario  # noqa: E402
from lc_env.scenarios.highway import (  # noqa: E402
    HighwayConfig,
    HighwayScenarioSampler,
    HighwayScene,
    _FastIDMVehicle,
    _FastRoad,
    simulate_lane_change,
)


def _make(**kw):
    kw.setdefault("traffic", "highway")
    return gym.make("LaneChange-v0", **kw).unwrapped


def _no_warnings(fn):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fn()
    assert [str(w.message) for w in caught] == []


@pytest.mark.slow
@pytest.mark.parametrize("safety_check", ["predict", "simulate"])
def test_checkers_pass_without_warnings(safety_check):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    _no_warnings(lambda: check_env(_make(safety_check=safety_check)))
    _no_warnings(lambda: sb3_check_env(_make(safety_check=safety_check), warn=True))


def test_highway_traffic_and_reset_info():
    env = _make()
    obs, info = env.reset(seed=0)
    assert env.traffic == "highway" and info["source"] == "highway"
    assert gym.make("LaneChange-v0").unwrapped.traffic == "synthetic"  # the default task
    assert env.observation_space.contains(obs)
    assert isinstance(info["resamples"], int) and info["resamples"] >= 0


def test_seeded_reset_reproduces_the_scenario():
    a = _make().reset(seed=11)
    b = _make().reset(seed=11)
    np.testing.assert_array_equal(a[0], b[0])
    assert a[1] == b[1]
    env = _make()
    env.reset(seed=11)
    s1 = env.scenario
    env.reset(seed=11)
    s2 = env.scenario
    for name in ("x", "y", "speed"):
        np.testing.assert_array_equal(getattr(s1.vehicles, name), getattr(s2.vehicles, name))


@pytest.mark.slow
def test_seeded_reset_reproduces_in_another_process():
    code = (
        "import gymnasium as gym;"
        "env = gym.make('lc_env:LaneChange-v0', traffic='highway');"
        "obs, info = env.reset(seed=5);"
        "print(obs.tobytes().hex(), info['resamples'])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    obs, info = _make().reset(seed=5)
    assert out.stdout.split() == [obs.tobytes().hex(), str(info["resamples"])]


@pytest.mark.slow
def test_scenarios_are_consistent_with_the_gap_acceptance_model():
    env = _make(lane_width=3.2)
    speeds, resamples = [], 0
    for seed in range(60):
        obs, info = env.reset(seed=seed)
        sc = env.scenario
        resamples += info["resamples"]
        speeds.append(sc.speed * 3.6)
        fr = feasible_range(sc.speed, sc.vehicles, sc.direction * 3.2, env.gap_acceptance)
        assert fr.feasible and (fr.sx_min, fr.sx_max) == (sc.sx_min, sc.sx_max)
        assert 5.0 <= sc.sx_min < sc.sx_max <= 250.0
        assert sc.scene.road.network.get_lane(("0", "1", 0)).width == 3.2
        assert np.isin(np.round(sc.scene.start_position[1], 9), [0.0, 3.2])
    assert 20 <= min(speeds) < 40 and 100 < max(speeds) <= 120
    assert resamples > 0  # infeasible draws happen and are counted


def test_spawn_puts_vehicles_ahead_and_behind_in_both_lanes():
    sampler = HighwayScenarioSampler(config=HighwayConfig(warmup_time=0.0))
    rng = np.random.default_rng(0)
    for _ in range(20):
        sc = sampler.sample(rng)
        v = sc.vehicles
        for lane_y in (0.0, sc.direction * 3.5):
            in_lane = np.abs(v.y - lane_y) < 0.1
            assert (v.x[in_lane] > 0).any() and (v.x[in_lane] < 0).any()


def test_fast_idm_reproduces_highway_env_idm():
    # Same initial traffic on highway-env's stock Road/StraightLane/IDMVehicle and on our fast
    # path; a slow leader makes the car behind it change lanes (MOBIL), so lateral control,
    # IDM and MOBIL are all exercised.
    w = 3.5
    stock_net = RoadNetwork()
    for i in range(2):
        stock_net.add_lane(
            "0", "1", StraightLane([0, i * w], [10000, i * w], width=w, speed_limit=None)
        )
    sampler = HighwayScenarioSampler(lane_width=w)
    init = [
        (400.0, 0, 30.0, 30.0),
        (430.0, 0, 20.0, 20.0),
        (330.0, 1, 26.0, 28.0),
        (520.0, 1, 24.0, 25.0),
    ]

    def build(road, cls):
        ego = Vehicle(road, np.array([360.0, 0.0]), 0.0, 27.0)
        road.vehicles.append(ego)
        for k, (x, lane, v, target) in enumerate(init):
            car = cls(road, np.array([x, lane * w]), 0.0, v, target_speed=target)
            car.DELTA = 3.6 + 0.2 * k
            road.vehicles.append(car)
        return road

    a = build(Road(network=stock_net, np_random=np.random.default_rng(0)), IDMVehicle)
    b = build(
        _FastRoad(network=sampler.network, np_random=np.random.default_rng(0)), _FastIDMVehicle
    )
    changed = False
    for _ in range(60):
        for road in (a, b):
            road.act()
            road.step(0.2)
        for va, vb in zip(a.vehicles, b.vehicles):
            np.testing.assert_allclose(vb.position, va.position, atol=1e-9, rtol=0)
            assert vb.speed == pytest.approx(va.speed, abs=1e-9)
            assert vb.heading == pytest.approx(va.heading, abs=1e-12)
            assert vb.lane_index[2] == va.lane_index[2]
        changed |= a.vehicles[1].lane_index[2] == 1
    assert changed  # the fast car did change lanes


def _hand_scene(others_spec, speed=25.0):
    sampler = HighwayScenarioSampler()
    road = _FastRoad(network=sampler.network, np_random=np.random.default_rng(0))
    ego = Vehicle(road, np.array([400.0, 0.0]), 0.0, speed)
    road.vehicles.append(ego)
    others = []
    for x, y, v in others_spec:
        car = _FastIDMVehicle(
            road, np.array([x, y]), 0.0, v, target_speed=v, enable_lane_change=False
        )
        car.check_collisions = False
        road.vehicles.append(car)
        others.append(car)
    vehicles = SurroundingVehicles(
        np.array([o.position[0] - 400.0 for o in others]),
        np.array([o.position[1] for o in others]),
        np.array([o.speed for o in others]),
        np.full(len(others), 5.0),
        np.full(len(others), 2.0),
    )
    scene = HighwayScene(road, ego, others, np.array([400.0, 0.0]), 5.0)
    return Scenario(speed, 5.0, 250.0, 3.5, "highway", 0, 1, vehicles, scene)


def test_closed_loop_detects_a_collision_with_a_car_alongside():
    sc = _hand_scene([(401.0, 3.5, 25.0)])
    out = simulate_lane_change(sc, 40.0)
    assert out["collision"] is True and out["min_gap"] < 0
    with pytest.raises(ValueError, match="simulated already"):
        simulate_lane_change(sc, 40.0)


def test_closed_loop_without_conflict_and_reacting_follower():
    # A follower in the target lane, 30 m behind at the same speed: no collision, and the IDM
    # follower reacts (brakes) once the ego is in front of it.
    sc = _hand_scene([(370.0, 3.5, 25.0)])
    out = simulate_lane_change(sc, 60.0, GapAcceptanceConfig())
    assert out["collision"] is False and 0 < out["min_gap"] < 30
    assert sc.scene.others[0].speed < 25.0
    # The ego ended in the target lane at x0 + V (T + post_horizon).
    assert sc.scene.ego.position[1] == pytest.approx(3.5)


def test_env_simulate_and_predict_info():
    for mode in ("predict", "simulate"):
        env = _make(safety_check=mode)
        rng = np.random.default_rng(0)
        for seed in range(8):
            env.reset(seed=seed)
            _, r, term, trunc, info = env.step(rng.uniform(-1, 1, 1).astype(np.float32))
            assert info["safety_check"] == mode and isinstance(info["collision"], bool)
            assert type(r) is float and term is True and trunc is False
            if mode == "predict":  # the range comes from the same model: in range means safe
                assert (
                    not info["collision"] and info["min_gap"] >= env.gap_acceptance.min_gap - 1e-9
                )


def test_given_scenario_in_highway_mode_has_no_traffic():
    env = _make(safety_check="simulate")
    env.reset(options={"scenario": [25.0, 40.0, 120.0]})
    _, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
    assert info["source"] == "given" and info["safety_check"] == "none"


def test_rgb_array_frame_draws_the_plan():
    env = _make(render_mode="rgb_array")
    env.reset(seed=2)
    before = env.render()
    env.step(np.zeros(1, dtype=np.float32))
    after = env.render()
    assert before.dtype == np.uint8 and before.ndim == 3 and before.shape[2] == 3
    assert before.std() > 10  # not a blank frame: road, lane lines and vehicles are drawn
    assert (before != after).any(axis=2).sum() > 100  # the planned path
    env.close()


def test_sync_vector_env():
    envs = gym.make_vec("LaneChange-v0", num_envs=2, vectorization_mode="sync", traffic="highway")
    try:
        obs, _ = envs.reset(seed=[3, 4])
        assert obs.shape == (2, 3)
        _, r, term, _, info = envs.step(np.zeros((2, 1), dtype=np.float32))
        assert term.all() and info["source"].tolist() == ["highway", "highway"]
    finally:
        envs.close()


@pytest.mark.parametrize(
    "kw",
    [
        {"lanes_count": 1},
        {"speed_range_kmh": (120.0, 20.0)},
        {"vehicles_ahead": (0.5, 2)},
        {"time_gap_range": (-1.0, 2.0)},
        {"speed_ratio_range": (0.8, 1.6)},
        {"warmup_time": -1.0},
        {"simulation_frequency": 0.0},
    ],
)
def test_highway_config_validation(kw):
    with pytest.raises(ValueError):
        HighwayConfig(**kw)


def test_config_objects_are_type_checked():
    # A mapping of the fields is a config too (JSON specs, RL Zoo env_kwargs); anything else not.
    assert _make(highway_config={"lanes_count": 3}).unwrapped._sampler.config.lanes_count == 3
    with pytest.raises(ValueError, match="highway_config must be a HighwayConfig or a mapping"):
        _make(highway_config=[("lanes_count", 3)])
    with pytest.raises(ValueError, match="highway_config applies only"):
        _make(traffic="synthetic", highway_config=HighwayConfig())
