"""Stable-Baselines3 agents: training end to end (tiny budgets), artifacts, shipped agents, RL loops."""

from __future__ import annotations

import functools
import importlib.util
import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import lc_env  # noqa: F401  (registers LaneChange-v0)
from planner.cli import main
from planner.evaluation.yardstick import yardstick_metrics, yardstick_scenarios

pytest.importorskip("stable_baselines3")
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402

from planner.agents.artifact import agent_metadata, load_agent  # noqa: E402
from planner.agents.config import Args  # noqa: E402
from planner.agents.policy import ObservationAffine, fold_vecnormalize  # noqa: E402
from planner.agents.training import train  # noqa: E402
from planner.catalog import PRETRAINED_DIR, SHIPPED_AGENTS, load_pretrained  # noqa: E402
from planner.io import write_manifest  # noqa: E402

TINY = {
    "timesteps": 300,
    "n_envs": 2,
    "learning_starts": 100,
    "batch_size": 64,
    "n_steps": 64,
    "eval_freq": 150,
    "eval_episodes": 20,
    "net_arch": (16, 16),
    "progress": False,
}
X_SMALL = yardstick_scenarios(n=200)


@functools.cache
def tiny_run(algo: str = "sac", seed: int = 0, **changes):
    return train(Args(profile="mobility", algo=algo, seed=seed, **{**TINY, **changes}))


def _in_action_space(env, action) -> bool:
    return env.action_space.contains(np.asarray(action, dtype=np.float32).reshape(1))


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_tiny_training_end_to_end(algo):
    result = tiny_run(algo)
    meta = result.metadata
    curve = meta["learning_curve"]
    assert [p["timesteps"] for p in curve][-1] >= TINY["timesteps"]
    assert len(curve) >= 2
    assert meta["best_timesteps"] in [p["timesteps"] for p in curve]
    y = meta["yardstick"]
    assert y["n"] == 2000 and y["mean_abs_sx_error"] >= 0
    assert y["oracle_mean_reward"] >= y["mean_reward"]
    env = gym.make("LaneChange-v0", traffic="synthetic", profile="mobility")
    obs, _ = env.reset(seed=1)
    action, state = result.model.predict(obs, deterministic=True)
    assert state is None and _in_action_space(env, action)


@pytest.mark.slow
def test_same_seed_same_agent():
    a = tiny_run("sac", 0).model.predict(X_SMALL.astype(np.float32))[0]
    b = train(Args(profile="mobility", algo="sac", seed=0, **TINY)).model.predict(
        X_SMALL.astype(np.float32)
    )[0]
    np.testing.assert_array_equal(a, b)


@pytest.mark.slow
def test_artifact_round_trip_and_checks(tmp_path):
    out = tmp_path / "agent"
    result = train(Args(profile="comfort", algo="ppo", out=str(out), **TINY))
    assert {p.name for p in out.iterdir() if not p.name.startswith(".")} == {
        "policy.safetensors",
        "agent.json",
        "manifest.json",
    }
    assert (out / "policy.safetensors").stat().st_size < 100_000
    model = load_agent(out)
    obs = X_SMALL.astype(np.float32)
    np.testing.assert_array_equal(model.predict(obs)[0], result.model.predict(obs)[0])
    meta = agent_metadata(out)
    assert meta["algo"] == "ppo" and meta["profile"] == "comfort"
    assert meta["architecture"]["net_arch"] == [16, 16]
    assert meta["architecture"]["activation"] == "Tanh"  # SB3's PPO default, stored by name
    # A corrupted weights file is caught by the checksum before it is parsed.
    original = (out / "policy.safetensors").read_bytes()
    blob = bytearray(original)
    blob[100] ^= 0xFF
    (out / "policy.safetensors").write_bytes(bytes(blob))
    with pytest.raises(ValueError, match="checksum mismatch"):
        load_agent(out)
    (out / "policy.safetensors").write_bytes(bytes(blob) + b"x")
    with pytest.raises(ValueError, match="but the artifact lists"):
        load_agent(out)
    (out / "policy.safetensors").write_bytes(original)
    # Edits of agent.json: caught by the manifest, and past it (rewritten) by the checks.
    meta_json = json.loads((out / "agent.json").read_text())
    meta_json["format_version"] = 99
    (out / "agent.json").write_text(json.dumps(meta_json))
    with pytest.raises(ValueError, match="agent.json: .*(checksum|but the artifact lists)"):
        load_agent(out)
    write_manifest(out, ("agent.json", "policy.safetensors"))
    with pytest.raises(ValueError, match="format version 99"):
        load_agent(out)
    with pytest.raises(ValueError, match="no agent artifact"):
        load_agent(tmp_path / "missing")
    meta_json["format_version"] = 2
    meta_json["weights"]["file"] = "../elsewhere/policy.safetensors"
    (out / "agent.json").write_text(json.dumps(meta_json))
    write_manifest(out, ("agent.json", "policy.safetensors"))
    with pytest.raises(ValueError, match="not in manifest.json"):
        load_agent(out)


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_sac_and_td3_agents_round_trip(tmp_path, algo):
    from planner.agents.artifact import save_agent

    result = tiny_run(algo)
    save_agent(result.model, tmp_path / algo, result.metadata)
    obs = X_SMALL.astype(np.float32)
    loaded = load_agent(tmp_path / algo)
    np.testing.assert_array_equal(loaded.predict(obs)[0], result.model.predict(obs)[0])
    assert type(loaded) is type(result.model)


def test_vecnormalize_statistics_are_folded_into_the_policy():
    from stable_baselines3 import SAC
    from stable_baselines3.common.running_mean_std import RunningMeanStd

    env = gym.make("LaneChange-v0", traffic="synthetic", profile="baseline")
    model = SAC(
        "MlpPolicy",
        env,
        policy_kwargs={
            "net_arch": [8],
            "features_extractor_class": ObservationAffine,
            "features_extractor_kwargs": {"mode": "identity"},
        },
        seed=0,
        device="cpu",
    )
    rms = RunningMeanStd(shape=(3,))
    rms.update(X_SMALL)
    obs = X_SMALL.astype(np.float32)
    normalised = np.clip((obs - rms.mean) / np.sqrt(rms.var + 1e-8), -10, 10).astype(np.float32)
    expected = model.predict(normalised, deterministic=True)[0]
    fold_vecnormalize(model.policy, rms, 1e-8, 10.0)
    np.testing.assert_allclose(model.predict(obs, deterministic=True)[0], expected, atol=1e-5)


@pytest.mark.slow
def test_vecnormalize_training_yields_a_raw_observation_model():
    result = tiny_run("sac", 0, obs_norm="vecnormalize")
    extractor = result.model.policy.actor.features_extractor
    assert isinstance(extractor, ObservationAffine)
    assert float(extractor.offset[0]) > 5.0  # the speed mean (m/s), not the identity's 0
    assert np.isfinite(result.metadata["yardstick"]["mean_abs_sx_error"])


@pytest.mark.slow
@pytest.mark.parametrize("vec_env", ["subproc", "gym-async"])
def test_subprocess_vector_envs_train(vec_env):
    result = train(Args(profile="baseline", vec_env=vec_env, **{**TINY, "timesteps": 200}))
    assert result.metadata["learning_curve"][-1]["timesteps"] >= 200


def test_gym_make_vec_async_adapter_steps():

    from planner.agents.envs import GymnasiumVecEnv, make_gym_vec_env

    venv = make_gym_vec_env(2, {"traffic": "synthetic", "profile": "comfort"})
    try:
        venv.seed(3)
        obs = venv.reset()
        assert obs.shape == (2, 3)
        obs2, rewards, dones, infos = venv.step(np.zeros((2, 1), dtype=np.float32))
        assert dones.all() and rewards.shape == (2,)
        for info in infos:
            assert "episode" in info and "sx" in info  # Monitor's and the env's final info
            assert info["terminal_observation"].shape == (3,)
    finally:
        venv.close()
    plain = gym.make_vec("lc_env:LaneChange-v0", num_envs=1, vectorization_mode="sync")
    with pytest.raises(ValueError, match="SAME_STEP"):
        GymnasiumVecEnv(plain)


def test_evaluate_policy_on_a_planner(request):
    if (PRETRAINED_DIR / "planner-pcomf").is_dir():
        planner = load_pretrained("planner-pcomf")
    else:  # a checkout without the shipped planners
        planner = request.getfixturevalue("tiny_gated")("comfort")
    env = Monitor(gym.make("LaneChange-v0", profile="comfort"))  # default: highway traffic
    env.reset(seed=0)
    mean, std = evaluate_policy(planner, env, n_eval_episodes=5)
    assert np.isfinite(mean) and np.isfinite(std)
    synthetic = Monitor(gym.make("LaneChange-v0", profile="comfort", traffic="synthetic"))
    rewards, lengths = evaluate_policy(
        planner, synthetic, n_eval_episodes=20, return_episode_rewards=True
    )
    assert lengths == [1] * 20 and all(r <= 0 for r in rewards)


@pytest.mark.parametrize("name", SHIPPED_AGENTS)
def test_shipped_agent_loads_and_predicts(name):
    if not (PRETRAINED_DIR / name).is_dir():
        pytest.skip(f"{name} is not shipped in this checkout")
    model = load_pretrained(name)
    profile = name.removeprefix("sb3-")
    env = gym.make("LaneChange-v0", traffic="synthetic", profile=profile)
    obs, _ = env.reset(seed=5)
    action, _ = model.predict(obs, deterministic=True)
    assert _in_action_space(env, action)
    mean, _ = evaluate_policy(model, Monitor(env), n_eval_episodes=10)
    assert np.isfinite(mean)
    # Raw observations in, correct actions out: the normalisation ships inside the model.
    assert yardstick_metrics(model, profile, X_SMALL)["mean_abs_sx_error"] < 10.0


@pytest.mark.parametrize(
    "changes, needle",
    [
        ({"algo": "dqn"}, "algo must be one of"),
        ({"timesteps": 0}, "timesteps must be an integer in [1, 1000000000]"),
        ({"net_arch": ()}, "net_arch must be positive"),
        ({"gamma": 1.5}, "gamma must be a finite number >= 0 and <= 1"),
        ({"ent_coef": "lots"}, "ent_coef must be 'auto', 'auto_<number>' or a number"),
        ({"algo": "ppo", "n_steps": 10, "n_envs": 1, "batch_size": 64}, "divisible by"),
    ],
)
def test_args_validation(changes, needle):
    with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        Args(**changes)


def test_cli_train_agent_writes_artifact_and_tensorboard(tmp_path, capsys):
    if importlib.util.find_spec("tensorboard") is None:
        pytest.skip("tensorboard is not installed")
    out, tb = tmp_path / "agent", tmp_path / "tb"
    argv = ["train-agent", "--profile", "baseline", "--algo", "td3", "--timesteps", "200"]
    argv += ["--n-envs", "2", "--learning-starts", "50", "--batch-size", "32", "--net-arch", "8"]
    argv += ["--eval-freq", "100", "--eval-episodes", "10", "--no-progress"]
    argv += ["--out", str(out), "--tensorboard", str(tb)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "mean |S_x - S_x*|" in text and str(out) in text
    assert agent_metadata(out)["algo"] == "td3"
    assert list(tb.rglob("events.out.tfevents*"))


def test_cli_bad_input_is_one_line(capsys, monkeypatch, tmp_path):
    assert main(["train-agent", "--timesteps", "0", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "timesteps must be" in err[0]
    assert not (tmp_path / "x").exists()
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda n, *a: None if n == "tensorboard" else real(n, *a)
    )
    assert main(["train-agent", "--tensorboard", str(tmp_path / "tb")]) == 2
    assert "lc-planner[tensorboard]" in capsys.readouterr().err


_ZOO_YAML = """\
LaneChange-v0:
  env_kwargs:
    traffic: synthetic
    profile: comfort
    observation: scaled
    reward_config: {excess_weight: 3.0, collision_penalty: 20.0}
  n_envs: 2
  n_timesteps: 300
  policy: MlpPolicy
  gamma: 0.0
  learning_starts: 100
"""


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("rl_zoo3") is None, reason="rl-zoo3 not installed")
@pytest.mark.parametrize(
    "algo, conf",
    [("sac", None), ("sac", "planner.agents.zoo.sac"), ("td3", "planner.agents.zoo.td3"),
     ("ppo", "planner.agents.zoo.ppo"), ("td3", "yaml")],
)  # fmt: skip
def test_rl_zoo_trains_with_tiny_budget(tmp_path, algo, conf):
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", algo, "--env", "LaneChange-v0"]
    cmd += ["--gym-packages", "lc_env", "-n", "300", "--seed", "0", "-f", str(tmp_path / "logs")]
    # One torch thread: rl_zoo3's default (all cores) crawls when the machine is busy.
    cmd += ["--eval-freq", "-1", "--num-threads", "1"]
    if conf is None:  # rl_zoo3's "default" hyperparameters; synthetic traffic keeps it quick
        cmd += ["--env-kwargs", "traffic:'synthetic'"]
    elif conf == "yaml":  # a user's own file, setting a config keyword as a plain mapping
        (tmp_path / "mine.yml").write_text(_ZOO_YAML)
        cmd += ["--conf-file", str(tmp_path / "mine.yml")]
    else:  # shipped in the package: a module path works wherever it is installed
        cmd += ["--conf-file", conf]
    if algo == "ppo":
        cmd += ["--hyperparams", "n_steps:64", "batch_size:64"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    zips = list(tmp_path.rglob("LaneChange-v0.zip"))
    assert zips
    run = zips[0].parent
    if conf == "yaml":
        saved = (run / "LaneChange-v0" / "config.yml").read_text()
        assert "excess_weight" in saved and "collision_penalty" in saved
    if conf is not None:
        assert not list(tmp_path.rglob("vecnormalize.pkl"))  # the scaled observation needs none
        argv = ["--run", str(run), "--algo", algo, "--profile", "comfort"]
        from scripts import load_script

        assert load_script("zoo_yardstick").main(argv) == 0
    if conf == "planner.agents.zoo.td3":  # rl_zoo3.enjoy as docs/rl.md runs it
        enjoy = [sys.executable, "-m", "rl_zoo3.enjoy", "--algo", algo, "--env", "LaneChange-v0"]
        enjoy += ["--gym-packages", "lc_env", "-f", str(tmp_path / "logs"), "--exp-id", "1"]
        enjoy += ["-n", "5", "--no-render", "--num-threads", "1"]
        res = subprocess.run(enjoy, capture_output=True, text=True, timeout=300, cwd=tmp_path)
        assert res.returncode == 0 and "Mean reward" in res.stdout, res.stderr[-2000:]


@pytest.mark.parametrize(
    "kw, needle",
    [
        (dict(gamma="0.5"), "gamma"),
        (dict(action_noise=None), "action_noise"),
        (dict(net_arch=64), "net_arch"),
        (dict(ent_coef="auto_x", algo="sac"), "ent_coef"),
        (dict(ent_coef="auto_0.1", algo="ppo"), "SAC only"),
        (dict(gradient_steps=True), "gradient_steps"),
        (dict(learning_rate=True), "learning_rate"),
    ],
)
def test_args_refuse_wrongly_typed_values(kw, needle):
    with pytest.raises(ValueError, match=needle):
        Args(**kw)
    assert Args(ent_coef=0.1).ent_coef == "0.1"
