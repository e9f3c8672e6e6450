"""Stable-Baselines3 agents: training end to end (tiny budgets), artifacts, shipped agents, RL loops."""

from __future__ import annotations

import functools
import importlib.util
import json
import shutil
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


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """``tiny(algo)``: ``(directory, TrainResult)`` of the TINY run of ``algo`` (mobility,
    seed 0), trained once per module and written to ``directory`` by ``train`` itself: the
    end-to-end, artifact, round-trip and vector-env tests share these runs."""
    root = tmp_path_factory.mktemp("tiny-agents")

    @functools.cache
    def run(algo: str):
        out = root / algo
        return out, train(Args(profile="mobility", algo=algo, seed=0, out=str(out), **TINY))

    return run


def _in_action_space(env, action) -> bool:
    return env.action_space.contains(np.asarray(action, dtype=np.float32).reshape(1))


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["sac", "td3", "ppo"])
def test_tiny_training_end_to_end(tiny, algo):
    result = tiny(algo)[1]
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
    # Without TensorBoard the run logs to no directory (SB3's default logger would have made an
    # empty SB3-<date> directory in the temporary directory).
    assert result.model.logger.get_dir() is None


@pytest.mark.slow
def test_artifact_round_trip_and_checks(tiny, tmp_path):
    written, result = tiny("ppo")  # train wrote it (out=); a copy is what gets tampered with
    out = tmp_path / "agent"
    shutil.copytree(written, out)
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
    assert meta["algo"] == "ppo" and meta["profile"] == "mobility"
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
def test_sac_and_td3_agents_round_trip(tiny, algo):
    out, result = tiny(algo)  # written by train (out=), i.e. by save_agent
    obs = X_SMALL.astype(np.float32)
    loaded = load_agent(out)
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
    # Half the TINY budget: the running statistics, not the training, are what is checked.
    small = {**TINY, "timesteps": 150, "learning_starts": 50, "eval_freq": 150}
    result = train(Args(profile="mobility", algo="sac", obs_norm="vecnormalize", **small))
    extractor = result.model.policy.actor.features_extractor
    assert isinstance(extractor, ObservationAffine)
    assert float(extractor.offset[0]) > 5.0  # the speed mean (m/s), not the identity's 0
    assert np.isfinite(result.metadata["yardstick"]["mean_abs_sx_error"])


@pytest.mark.slow
@pytest.mark.parametrize("vec_env", ["subproc", "gym-async"])
def test_subprocess_vector_envs_train_the_same_agent(tiny, vec_env):
    """Worker processes step the environments, and the seed alone fixes the agent: the run is
    the in-process (dummy) TINY run's, action for action. So this is also the same-seed,
    same-agent check (SAC: its sampled actions and entropy tuning draw on torch's generator)."""
    result = train(Args(profile="mobility", algo="sac", seed=0, vec_env=vec_env, **TINY))
    assert result.metadata["learning_curve"][-1]["timesteps"] >= TINY["timesteps"]
    obs = X_SMALL.astype(np.float32)
    expected = tiny("sac")[1].model.predict(obs)[0]
    np.testing.assert_array_equal(result.model.predict(obs)[0], expected)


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
    plain = gym.make_vec(
        "lc_env:LaneChange-v0", num_envs=1, vectorization_mode="sync", traffic="synthetic"
    )
    with pytest.raises(ValueError, match="SAME_STEP"):
        GymnasiumVecEnv(plain)


def test_evaluate_policy_on_a_planner(request):
    if (PRETRAINED_DIR / "planner-pcomf").is_dir():
        planner = load_pretrained("planner-pcomf")
    else:  # a checkout without the shipped planners
        planner = request.getfixturevalue("tiny_gated")("comfort")
    env = Monitor(gym.make("LaneChange-v0", profile="comfort"))  # default: synthetic traffic
    env.reset(seed=0)
    mean, std = evaluate_policy(planner, env, n_eval_episodes=5)
    assert np.isfinite(mean) and np.isfinite(std)
    assert env.unwrapped.traffic == "synthetic"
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
        ({"timesteps": 0}, "timesteps must be an integer in [1, 50000000]"),
        ({"net_arch": ()}, "net_arch must be positive"),
        ({"gamma": 1.5}, "gamma must be a finite number >= 0 and <= 1"),
        ({"ent_coef": "lots"}, "ent_coef must be 'auto', 'auto_<number>' or a number"),
        ({"algo": "ppo", "n_steps": 10, "n_envs": 1, "batch_size": 64}, "divisible by"),
    ],
)
def test_args_validation(changes, needle):
    with pytest.raises(ValueError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        Args(**changes)


@pytest.mark.slow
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

ZOO_RUNS = [("sac", None), ("sac", "planner.agents.zoo.sac"), ("td3", "planner.agents.zoo.td3"),
            ("ppo", "planner.agents.zoo.ppo"), ("td3", "yaml")]  # fmt: skip
"""rl_zoo3 runs: (algorithm, configuration). None: rl_zoo3's own "default" hyperparameters on
the environment's default task (synthetic traffic, SI observation); a module path: shipped in
the package, so it works wherever it is installed; "yaml": a user's own file, setting a config
keyword as a plain mapping."""

ZOO_ENV_KWARGS_RUNS = {
    "td3-mobility": ["--env-kwargs", "profile:'mobility'", "--log-interval", "40"],
    "td3-no-profile": ["--env-kwargs", "lane_width:3.2"],
    "td3-unquoted": ["--env-kwargs", "profile:mobility"],
}
"""rl_zoo3 runs of the shipped TD3 module with ``--env-kwargs`` as docs/rl.md writes them (a
shell's ``profile:"'mobility'"`` is the argument ``profile:'mobility'``), each one's name →
its extra arguments: the module's env settings survive a replaced ``env_kwargs`` (the scaled
observation) or are refused when they would not (a left-out profile); an unquoted string is
rl_zoo3's own NameError; ``--log-interval 40`` writes one table per 40 episodes."""

_ZOO_DRIVER = """\
import contextlib, json, runpy, sys, traceback
from pathlib import Path

logs, runs, failures = Path(sys.argv[1]), json.loads(sys.argv[2]), {}
for name, argv in runs:
    sys.argv = list(argv)
    with open(logs / (name + ".log"), "w") as log, contextlib.redirect_stdout(log):
        try:
            runpy.run_module(argv[0], run_name="__main__", alter_sys=True)
        except SystemExit as exc:
            if exc.code not in (0, None):
                failures[name] = traceback.format_exc()
        except BaseException:
            failures[name] = traceback.format_exc()
(logs / "failures.json").write_text(json.dumps(failures))
"""
"""Runs ``python -m MODULE ARGS...`` for each (name, [MODULE, *ARGS]) in one process, as
``python -m`` does (``runpy``, ``__main__``), each one's output into NAME.log: one start of
Python, torch and rl_zoo3 for all the runs instead of one per run."""


def _zoo_name(algo: str, conf: str | None) -> str:
    return f"{algo}-{conf}"


def _zoo_runs(tmp) -> list:
    """(name, argv) of every run of ZOO_RUNS with ``rl_zoo3.train`` (120 steps each: the 20
    after the off-policy ``learning_starts`` of 100 are gradient steps, PPO collects one
    rollout), then ``rl_zoo3.enjoy`` on the shipped TD3 configuration's run as docs/rl.md runs
    it; each run's logs under ``tmp / name`` (``-f``)."""
    runs = []
    for algo, conf in ZOO_RUNS:
        name = _zoo_name(algo, conf)
        argv = ["rl_zoo3.train", "--algo", algo, "--env", "LaneChange-v0", "--gym-packages"]
        argv += ["lc_env", "-n", "120", "--seed", "0", "-f", str(tmp / name)]
        # One torch thread: rl_zoo3's default (all cores) crawls when the machine is busy.
        argv += ["--eval-freq", "-1", "--num-threads", "1"]
        if conf is not None:  # None: the default task (synthetic traffic) keeps it quick
            argv += ["--conf-file", str(tmp / "mine.yml") if conf == "yaml" else conf]
        if algo == "ppo":
            argv += ["--hyperparams", "n_steps:64", "batch_size:64"]
        runs.append((name, argv))
    for name, extra in ZOO_ENV_KWARGS_RUNS.items():
        argv = ["rl_zoo3.train", "--algo", "td3", "--env", "LaneChange-v0", "--gym-packages"]
        argv += ["lc_env", "-n", "120", "--seed", "0", "-f", str(tmp / name), "--eval-freq"]
        argv += ["-1", "--num-threads", "1", "--conf-file", "planner.agents.zoo.td3", *extra]
        runs.append((name, argv))
    td3 = tmp / _zoo_name("td3", "planner.agents.zoo.td3")
    enjoy = ["rl_zoo3.enjoy", "--algo", "td3", "--env", "LaneChange-v0", "--gym-packages"]
    enjoy += ["lc_env", "-f", str(td3), "--exp-id", "1", "-n", "5", "--no-render"]
    return [*runs, ("enjoy", [*enjoy, "--num-threads", "1"])]


@pytest.fixture(scope="module", autouse=True)
def _zoo_started(request, tmp_path_factory):
    """Starts the zoo runs' subprocess as this module's first test starts, when a zoo test is
    selected: it works on the second core while the in-process tests before the zoo tests
    train. ``(directory, process)``, or None; the process is killed if still running at the
    module's end."""
    selected = any(
        getattr(item, "originalname", None)
        in ("test_rl_zoo_trains_with_tiny_budget", "test_rl_zoo_env_kwargs_keep_the_module_task")
        and item.module is request.module
        for item in request.session.items
    )
    if not selected or importlib.util.find_spec("rl_zoo3") is None:
        yield None
        return
    tmp = tmp_path_factory.mktemp("zoo")
    (tmp / "mine.yml").write_text(_ZOO_YAML)
    cmd = [sys.executable, "-c", _ZOO_DRIVER, str(tmp), json.dumps(_zoo_runs(tmp))]
    with open(tmp / "driver.out", "w") as out:  # files, not pipes: nobody reads them meanwhile
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, cwd=tmp)
    try:
        yield tmp, proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()


@pytest.fixture(scope="module")
def zoo(_zoo_started):
    """The zoo runs, finished: their directory and the runs that failed (name → traceback)."""
    tmp, proc = _zoo_started
    assert proc.wait(timeout=600) == 0, (tmp / "driver.out").read_text()[-4000:]
    return tmp, json.loads((tmp / "failures.json").read_text())


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("rl_zoo3") is None, reason="rl-zoo3 not installed")
@pytest.mark.parametrize("algo, conf", ZOO_RUNS)
def test_rl_zoo_trains_with_tiny_budget(zoo, algo, conf):
    logs, failures = zoo
    name = _zoo_name(algo, conf)
    assert name not in failures, failures.get(name)
    zips = list((logs / name).rglob("LaneChange-v0.zip"))
    assert zips
    run = zips[0].parent
    if conf == "yaml":
        saved = (run / "LaneChange-v0" / "config.yml").read_text()
        assert "excess_weight" in saved and "collision_penalty" in saved
    if conf is not None:
        assert not list(run.rglob("vecnormalize.pkl"))  # the scaled observation needs none
    if conf is not None and conf != "yaml":  # each algorithm's zoo model, scored once
        argv = ["--run", str(run), "--algo", algo, "--profile", "comfort"]
        from scripts import load_script

        assert load_script("zoo_yardstick").main(argv) == 0
    if conf == "planner.agents.zoo.td3":  # rl_zoo3.enjoy as docs/rl.md runs it
        assert "enjoy" not in failures, failures.get("enjoy")
        assert "Mean reward" in (logs / "enjoy.log").read_text()


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("rl_zoo3") is None, reason="rl-zoo3 not installed")
def test_rl_zoo_env_kwargs_keep_the_module_task(zoo):
    from stable_baselines3 import TD3

    logs, failures = zoo
    assert "td3-mobility" not in failures, failures.get("td3-mobility")
    run = next((logs / "td3-mobility").rglob("LaneChange-v0.zip")).parent
    saved = (run / "LaneChange-v0" / "config.yml").read_text()
    assert "profile: mobility" in saved and "planner.agents.zoo.ZooSettings" in saved
    # The replaced env_kwargs named no observation: the module's scaled one survived.
    model = TD3.load(run / "LaneChange-v0.zip", device="cpu")
    assert model.observation_space == gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
    # --log-interval 40: one table per 40 episodes (120 steps of one-step episodes).
    assert (logs / "td3-mobility.log").read_text().count("| time/") == 3
    assert "profile:\"'comfort'\"" in failures.get("td3-no-profile", "")
    assert "NameError" in failures.get("td3-unquoted", "")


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
