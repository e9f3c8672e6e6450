"""``tracking=`` in LaneChange-v0 and its native vector env: the lane change is driven, scored on
what the vehicle did, and ``tracking=None`` keeps today's behaviour."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec

import lc_env  # noqa: F401  (registers LaneChange-v0)
from lc_env.tracking.scores import DRIVEN_KEYS

ACTIONS = (-0.6, 0.0, 0.5)


def _episode(env, seed: int, action: float):
    env.reset(seed=seed)
    _, reward, *_, info = env.step(np.array([action], dtype=np.float32))
    return reward, info


def test_no_tracking_is_todays_env():
    plain = gym.make("LaneChange-v0")
    none = gym.make("LaneChange-v0", tracking=None)
    for seed, a in zip((1, 2, 3), ACTIONS):
        r0, i0 = _episode(plain, seed, a)
        r1, i1 = _episode(none, seed, a)
        assert r0 == r1 and i0.keys() == i1.keys() and not set(DRIVEN_KEYS) & i0.keys()
        for k, v in i0.items():
            assert v == i1[k] or (isinstance(v, float) and math.isnan(v)), k


@pytest.mark.parametrize("family", ["cubic", "quintic"])
def test_tracking_drives_and_scores_the_driven_lane_change(family):
    planned = gym.make("LaneChange-v0", family=family)
    driven = gym.make("LaneChange-v0", family=family, tracking="st")
    r_plan, i_plan = _episode(planned, 4, 0.0)
    r, info = _episode(driven, 4, 0.0)
    assert info["planned_reward"] == r_plan and info["reward"] == r
    for key in (*DRIVEN_KEYS, "driven_meets_limit", "planned_reward"):
        value = info[key]
        assert type(value) in (float, bool), (key, type(value))
    assert info["tracking_ok"] and info["driven_duration"] >= info["duration"]
    # the reward's formula on the driven figures (lc_env.scoring's, with T and peak driven)
    t_ref = math.sqrt(driven.unwrapped.family.peak_accel * 3.5 / driven.unwrapped.a_lim)
    excess = max(0.0, math.log(info["driven_peak_lateral_accel"] / driven.unwrapped.a_lim))
    assert r == pytest.approx(-info["driven_duration"] / t_ref - 2.0 * excess, rel=1e-12)
    # the plan's own figures are still there, unchanged
    assert info["peak_lateral_accel"] == i_plan["peak_lateral_accel"]


def test_a_lane_change_the_vehicle_cannot_complete_scores_worse_than_its_plan():
    env = gym.make("LaneChange-v0", tracking="st")
    env.reset(options={"scenario": [33.0, 5.0, 250.0]})  # 5 m at 119 km/h
    _, reward, *_, info = env.step(np.array([-1.0], dtype=np.float32))
    assert not info["tracking_ok"] and reward < info["planned_reward"] - 30.0
    assert info["driven_duration"] > info["duration"] + 1.0  # the whole window, not the crash


@pytest.mark.slow
def test_the_vector_env_drives_the_same_episodes():
    n = 6
    venv = gym.make_vec("LaneChange-v0", num_envs=n, tracking="st", autoreset_mode="SAME_STEP")
    venv.reset(seed=10)
    actions = np.linspace(-0.8, 0.8, n, dtype=np.float32)[:, None]
    _, rewards, *_, info = venv.step(actions)
    final = info["final_info"]
    single = gym.make("LaneChange-v0", tracking="st")
    for i in range(n):
        r, one = _episode(single, 10 + i, float(actions[i, 0]))
        assert rewards[i] == pytest.approx(r, rel=1e-9)
        for key in DRIVEN_KEYS:
            assert final[key][i] == pytest.approx(one[key], rel=1e-9, abs=1e-12), key
    venv.close()


def test_tracking_survives_a_json_spec_and_bad_values_are_refused():
    env = gym.make("LaneChange-v0", tracking={"model": "ks", "controller": {"actuator_lag": 0.1}})
    again = gym.make(EnvSpec.from_json(env.spec.to_json()))
    assert again.unwrapped.tracking == env.unwrapped.tracking
    assert again.unwrapped.tracking.controller.actuator_lag == 0.1
    assert gym.make("LaneChange-v0", tracking="none").unwrapped.tracking is None  # the CLI's word
    for bad, needle in (("mb", "tracking must be one of"), ({"dt": 1.0}, "dt must be a finite")):
        with pytest.raises(ValueError, match=needle):
            gym.make("LaneChange-v0", tracking=bad)
        with pytest.raises(ValueError, match=needle):
            gym.make_vec("LaneChange-v0", num_envs=2, tracking=bad)
