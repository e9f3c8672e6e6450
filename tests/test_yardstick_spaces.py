"""The yardstick feeds a policy the observation it takes: read from the policy, or told, and a
mismatch it cannot resolve refused; never silently the wrong one (issue 30: a plain SB3 TD3
trained on ``observation="scaled"`` was fed SI observations and scored 56.13 m off)."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces

from lc_env.actions import action_to_sx, sx_from_predict, sx_to_action
from lc_env.observation import observation_space, observation_to_si, to_observation
from lc_env.profiles import profile_limit
from lc_env.scoring import score
from planner.catalog import SHIPPED, load_pretrained
from planner.evaluation.policies import PredictPolicy
from planner.evaluation.yardstick import (
    declared_observations,
    policy_observation,
    space_observation,
    yardstick_metrics,
    yardstick_scenarios,
)
from planner.oracle import optimal_sx

X = yardstick_scenarios(200)
COMFORT = profile_limit("comfort")


class Oracle:
    """The comfort optimum from an observation of one kind: what a well-trained model of that
    kind does. Fed SI values, the scaled one saturates on a = +1 (S_x,max), as a tanh network
    does on inputs of 5 to 250."""

    def __init__(self, kind: str, space: object = "same") -> None:
        self.kind = kind
        if space == "same":
            self.observation_space = observation_space(kind)
        elif space is not None:
            self.observation_space = space

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float64)
        if self.kind == "scaled" and np.abs(obs).max() > 1.0 + 1e-4:
            return np.ones((len(obs), 1), np.float32), state
        si = obs if self.kind == "si" else observation_to_si(obs)
        sx = optimal_sx(si[:, 0], si[:, 1], si[:, 2], COMFORT)
        return sx_to_action(sx, si[:, 1], si[:, 2]).astype(np.float32)[:, None], state


class Constant:
    """Ignores the observation: takes either kind alike."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(observation), 1), np.float32), state


def _error(policy, **kw) -> float:
    return yardstick_metrics(policy, "comfort", X, **kw)["mean_abs_sx_error"]


@pytest.mark.parametrize("kind", ["si", "scaled"])
def test_a_model_is_fed_the_observation_of_its_space(kind):
    model = Oracle(kind)
    assert space_observation(model.observation_space) == kind
    assert policy_observation(model) == kind
    assert _error(model) < 1e-2  # the right kind: the optimum, to float32 rounding
    assert _error(model, observation=kind) == _error(model)
    if kind == "scaled":  # what feeding it SI observations, as the yardstick did, scores
        sx = sx_from_predict(model, X)
        assert np.abs(sx - optimal_sx(X[:, 0], X[:, 1], X[:, 2], COMFORT)).mean() > 10.0


def test_a_told_observation_must_agree_with_the_declared_space():
    with pytest.raises(ValueError, match=r"^observation: 'si', but the policy takes scaled"):
        _error(Oracle("scaled"), observation="si")
    with pytest.raises(ValueError, match=r"^observation must be one of"):
        _error(Oracle("si"), observation="raw")


def test_a_space_that_is_neither_observation_is_refused_even_when_told():
    odd = Oracle("si", space=spaces.Box(-10.0, 10.0, shape=(3,), dtype=np.float32))
    for kw in ({}, {"observation": "si"}):
        with pytest.raises(ValueError, match="neither LaneChange-v0's SI observation space"):
            _error(odd, **kw)
    with pytest.raises(ValueError, match="observation_space"):
        _error(Oracle("si", space=spaces.Discrete(3)))


def test_a_plain_model_behind_vecnormalize_is_refused():
    class Normalised(Oracle):
        def get_vec_normalize_env(self):
            return object()  # SB3: the VecNormalize wrapper it trains behind

    with pytest.raises(ValueError, match="trains behind VecNormalize"):
        _error(Normalised("si"))

    class Declaring(Normalised):  # this package's agents declare what they take
        observations = ("si",)

    with pytest.raises(ValueError, match="trains behind VecNormalize"):
        _error(Declaring("si"))


def test_a_policy_that_declares_nothing_is_told_or_asked_on_both():
    wrapper = Oracle("scaled", space=None)  # a wrapper around a scaled model, space not kept
    assert declared_observations(wrapper) is None and policy_observation(wrapper) is None
    with pytest.raises(ValueError, match=r"^observation: the policy \(Oracle\) declares no"):
        _error(wrapper)
    assert _error(wrapper, observation="scaled") < 1e-2
    # One that plans alike on both is scored: whichever it takes, the figures are the same.
    assert _error(Constant()) == _error(Constant(), observation="si")
    assert _error(Constant(), observation="scaled") == _error(Constant(), observation="si")


def test_the_planners_take_either_observation():
    if not SHIPPED["benchmark-2"].path.is_dir():
        pytest.skip("benchmark-2 is not shipped in this checkout")
    planner = load_pretrained("benchmark-2")
    assert policy_observation(planner) == "si"
    assert policy_observation(planner, "scaled") == "scaled"
    figures = {kind: _error(planner, observation=kind) for kind in ("si", "scaled")}
    assert figures["si"] == pytest.approx(figures["scaled"], abs=1e-3)
    assert _error(planner) == figures["si"]


def test_declared_observations_must_be_kinds():
    class Says:
        observations = ("metric",)

        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            raise AssertionError("not called")

    with pytest.raises(ValueError, match="observations must be a tuple of"):
        _error(Says())


def test_the_study_feeds_a_predict_policy_its_declared_observation():
    assert PredictPolicy("s", Oracle("scaled"), "comfort").observation == "scaled"
    assert PredictPolicy("c", Constant(), "comfort").observation == "si"  # the study's default
    choice = PredictPolicy("s", Oracle("scaled"), "comfort").choose(X)
    np.testing.assert_allclose(choice.sx, optimal_sx(X[:, 0], X[:, 1], X[:, 2], COMFORT), atol=1e-2)
    with pytest.raises(ValueError, match="^policy 'o': its observation_space"):
        PredictPolicy("o", Oracle("si", space=spaces.Box(-5.0, 5.0, (3,))), "comfort")


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["si", "scaled"])
def test_a_plain_sb3_td3_on_either_observation(kind):
    pytest.importorskip("stable_baselines3")
    import gymnasium as gym
    import stable_baselines3 as sb3

    env = gym.make("lc_env:LaneChange-v0", traffic="synthetic", observation=kind)
    model = sb3.TD3("MlpPolicy", env, buffer_size=1, seed=0, device="cpu")  # SB3's own class
    assert type(model) is sb3.TD3 and space_observation(model.observation_space) == kind
    action, _ = model.predict(to_observation(X, kind), deterministic=True)
    sx = action_to_sx(np.asarray(action, np.float64)[:, 0], X[:, 1], X[:, 2])
    s = score(sx, X[:, 0], X[:, 1], X[:, 2], COMFORT)
    m = yardstick_metrics(model, "comfort", X)
    assert m["mean_abs_sx_error"] == float(np.abs(s.sx - s.sx_star).mean())
    assert m["mean_reward"] == float(s.reward.mean())
    other = "si" if kind == "scaled" else "scaled"
    with pytest.raises(ValueError, match=f"^observation: '{other}', but the policy takes {kind}"):
        yardstick_metrics(model, "comfort", X, observation=other)
    assert PredictPolicy("td3", model, "comfort").observation == kind


@pytest.mark.slow
def test_the_packages_agents_take_either_observation():
    pytest.importorskip("stable_baselines3")
    if not SHIPPED["sb3-comfort"].path.is_dir():
        pytest.skip("sb3-comfort is not shipped in this checkout")
    agent = load_pretrained("sb3-comfort")
    assert agent.observations == ("si", "scaled") and policy_observation(agent) == "si"
    figures = {kind: _error(agent, observation=kind) for kind in ("si", "scaled")}
    assert figures["si"] == pytest.approx(figures["scaled"], abs=1e-3)
