"""The native vector env in every autoreset mode Gymnasium defines, against ``SyncVectorEnv`` of
``LaneChangeEnv`` step by step, and under Gymnasium's own vector wrappers."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.wrappers import vector as vw

import lc_env  # noqa: F401  (registers LaneChange-v0)
from lc_env.env import LaneChangeEnv
from lc_env.vector import LaneChangeVectorEnv

MODES = list(AutoresetMode)
N = 4


def _native(mode: AutoresetMode, n: int = N, **kw) -> LaneChangeVectorEnv:
    return gym.make_vec("lc_env:LaneChange-v0", num_envs=n, autoreset_mode=mode, **kw)


def _sync(mode: AutoresetMode, n: int = N, **kw) -> SyncVectorEnv:
    return gym.make_vec("lc_env:LaneChange-v0", num_envs=n, vectorization_mode="sync",
                        vector_kwargs={"autoreset_mode": mode}, **kw)  # fmt: skip


def _actions(steps: int, n: int = N, seed: int = 0) -> np.ndarray:
    """Fixed actions (steps, n, 1), some outside [-1, 1] (clipped by both)."""
    return np.random.default_rng(seed).uniform(-1.3, 1.3, (steps, n, 1)).astype(np.float32)


def _same_value(a, b) -> bool:
    if isinstance(a, (float, np.floating)) and isinstance(b, (float, np.floating)):
        # rewards and scores: numpy's log may differ from math.log in the last bit
        return a == b or math.isclose(a, b, rel_tol=1e-12)
    return a == b


def _assert_same_info(got: dict, want: dict, where: str) -> None:
    """The same keys and masks, and the same value wherever the mask is set (SyncVectorEnv
    fills the others with zeros or None; string columns are object arrays there)."""
    assert set(got) == set(want), f"{where}: {sorted(set(got) ^ set(want))}"
    for key, value in want.items():
        if key.startswith("_"):
            np.testing.assert_array_equal(got[key], value, err_msg=f"{where}: {key}")
        elif isinstance(value, dict):
            _assert_same_info(got[key], value, f"{where}.{key}")
        else:
            for i in np.flatnonzero(want[f"_{key}"]):
                g, w = got[key][i], value[i]
                if isinstance(w, np.ndarray):  # final_obs
                    np.testing.assert_array_equal(g, w, err_msg=f"{where}: {key}[{i}]")
                else:
                    assert _same_value(g, w), f"{where}: {key}[{i}] {g!r} != {w!r}"


def _assert_same_step(got, want, where: str) -> None:
    obs, reward, term, trunc, info = got
    np.testing.assert_array_equal(obs, want[0], err_msg=f"{where}: observations")
    assert obs.dtype == want[0].dtype and reward.dtype == want[1].dtype
    np.testing.assert_allclose(reward, want[1], rtol=1e-12, atol=0, err_msg=f"{where}: rewards")
    np.testing.assert_array_equal(term, want[2], err_msg=f"{where}: terminated")
    np.testing.assert_array_equal(trunc, want[3], err_msg=f"{where}: truncated")
    _assert_same_info(info, want[4], where)


def _run_in_lockstep(mode: AutoresetMode, steps: int = 30, **kw) -> None:
    """Native and sync env side by side from the same seeded reset, with the same actions; in
    DISABLED mode the finished sub-environments are reset through ``reset_mask``."""
    native, sync = _native(mode, **kw), _sync(mode, **kw)
    got, want = native.reset(seed=7), sync.reset(seed=7)
    np.testing.assert_array_equal(got[0], want[0])
    _assert_same_info(got[1], want[1], "reset")
    for k, action in enumerate(_actions(steps)):
        got, want = native.step(action), sync.step(action)
        _assert_same_step(got, want, f"{mode.name} step {k}")
        done = np.logical_or(want[2], want[3])
        if mode is AutoresetMode.DISABLED and done.any():
            got = native.reset(options={"reset_mask": done.copy()})
            want = sync.reset(options={"reset_mask": done.copy()})
            np.testing.assert_array_equal(got[0], want[0])
            _assert_same_info(got[1], want[1], f"reset after step {k}")
    sync.close()


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
def test_every_mode_behaves_as_sync_vector_env(mode):
    _run_in_lockstep(mode)


def test_next_step_has_a_reset_only_step_after_every_episode():
    venv = _native(AutoresetMode.NEXT_STEP)
    obs0, _ = venv.reset(seed=0)
    obs, reward, term, trunc, info = venv.step(np.zeros((N, 1), np.float32))
    np.testing.assert_array_equal(obs, obs0)  # the observation acted on, as LaneChangeEnv's
    assert term.all() and "sx" in info and "final_info" not in info
    obs, reward, term, trunc, info = venv.step(np.full((N, 1), 0.7, np.float32))
    assert (reward == 0).all() and not term.any() and not trunc.any()  # action ignored
    assert "sx" not in info and info["_sx_star"].all()  # the new episodes' reset infos
    assert not np.array_equal(obs, obs0)


def test_same_step_has_no_reset_only_steps():
    venv = _native(AutoresetMode.SAME_STEP)
    venv.reset(seed=0)
    for _ in range(3):
        _, reward, term, _, info = venv.step(np.zeros((N, 1), np.float32))
        assert term.all() and (reward < 0).all() and info["_final_info"].all()


def test_partial_reset_masks_and_unseeded_resets_behave_as_sync_vector_env():
    for mode in MODES:
        native, sync = _native(mode), _sync(mode)
        native.reset(seed=3), sync.reset(seed=3)
        acts = _actions(6, seed=1)
        _assert_same_step(native.step(acts[0]), sync.step(acts[0]), f"{mode.name} 0")
        mask = np.array([True, False, True, False])
        got = native.reset(options={"reset_mask": mask})
        want = sync.reset(options={"reset_mask": mask})
        np.testing.assert_array_equal(got[0], want[0])
        _assert_same_info(got[1], want[1], f"{mode.name} masked reset")
        if mode is AutoresetMode.DISABLED:
            # Sub-environments 1 and 3 have ended: stepping is refused, as Gymnasium's
            # SyncVectorEnv refuses it (there by an assertion).
            with pytest.raises(gym.error.ResetNeeded, match=r"\[1, 3\]"):
                native.step(acts[1])
            with pytest.raises(AssertionError):
                sync.step(acts[1])
            continue
        for k in (1, 2, 3):  # NEXT_STEP: 0 and 2 finish while 1 and 3 reset, then the reverse
            _assert_same_step(native.step(acts[k]), sync.step(acts[k]), f"{mode.name} {k}")
        got, want = native.reset(), sync.reset()  # unseeded: every generator continues
        np.testing.assert_array_equal(got[0], want[0])
        _assert_same_step(native.step(acts[4]), sync.step(acts[4]), f"{mode.name} 4")
        sync.close()


def test_a_seed_list_with_none_continues_those_sub_environments():
    native, sync = _native(AutoresetMode.SAME_STEP), _sync(AutoresetMode.SAME_STEP)
    native.reset(seed=0), sync.reset(seed=0)
    acts = _actions(2)
    _assert_same_step(native.step(acts[0]), sync.step(acts[0]), "step")
    seeds = [None, 11, None, 12]
    np.testing.assert_array_equal(native.reset(seed=seeds)[0], sync.reset(seed=seeds)[0])
    _assert_same_step(native.step(acts[1]), sync.step(acts[1]), "after")


@pytest.mark.parametrize(
    "value, mode",
    [(AutoresetMode.SAME_STEP, AutoresetMode.SAME_STEP), ("SAME_STEP", AutoresetMode.SAME_STEP),
     ("same_step", AutoresetMode.SAME_STEP), ("SameStep", AutoresetMode.SAME_STEP),
     ("DISABLED", AutoresetMode.DISABLED), ("NextStep", AutoresetMode.NEXT_STEP)],
)  # fmt: skip
def test_the_mode_is_a_keyword_taking_the_enum_or_its_name(value, mode):
    venv = _native(value)
    assert venv.autoreset_mode is mode and venv.metadata["autoreset_mode"] is mode
    assert LaneChangeVectorEnv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert _native(AutoresetMode.NEXT_STEP).metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP


def test_bad_modes_and_masks_are_refused_naming_them():
    with pytest.raises(ValueError, match="autoreset_mode must be one of NEXT_STEP, SAME_STEP"):
        _native("sometimes")
    with pytest.raises(gym.error.Error, match="vector_kwargs"):  # Gymnasium's own refusal
        gym.make_vec("LaneChange-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     vector_kwargs={"autoreset_mode": AutoresetMode.SAME_STEP})  # fmt: skip
    venv = _native(AutoresetMode.DISABLED)
    with pytest.raises(ValueError, match="needs a first reset"):
        venv.reset(options={"reset_mask": np.array([True, False, False, False])})
    venv.reset(seed=0)
    for bad in ([True] * N, np.ones(N, int), np.ones(N + 1, bool)):
        with pytest.raises(ValueError, match=r"reset_mask'\] must be a numpy bool array"):
            venv.reset(options={"reset_mask": bad})
    with pytest.raises(ValueError, match="at least one"):
        venv.reset(options={"reset_mask": np.zeros(N, bool)})
    options = {"reset_mask": np.ones(N, bool)}
    venv.reset(options=options)
    assert options == {}  # taken out, as SyncVectorEnv takes it


# --------------------------------------------------------------- Gymnasium's vector wrappers

WRAPPERS = {
    "NormalizeObservation": vw.NormalizeObservation,
    "NormalizeReward": vw.NormalizeReward,
    "RecordEpisodeStatistics": vw.RecordEpisodeStatistics,
    "ClipAction": vw.ClipAction,
    "RescaleAction": lambda env: vw.RescaleAction(
        env, min_action=np.float32(-2), max_action=np.float32(2)
    ),
}


def _allowed(name: str, mode: AutoresetMode) -> bool:
    """Gymnasium's NormalizeObservation takes NEXT_STEP only; the others take every mode."""
    return name != "NormalizeObservation" or mode is AutoresetMode.NEXT_STEP


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
@pytest.mark.parametrize("name", list(WRAPPERS))
def test_gymnasium_vector_wrappers_work_in_every_mode_they_allow(name, mode):
    wrap = WRAPPERS[name]
    if not _allowed(name, mode):
        with pytest.raises(ValueError, match="NEXT_STEP"):
            wrap(_native(mode))
        with pytest.raises(ValueError, match="NEXT_STEP"):
            wrap(_sync(mode))
        return
    native, sync = wrap(_native(mode)), wrap(_sync(mode))
    got, want = native.reset(seed=5), sync.reset(seed=5)
    np.testing.assert_allclose(got[0], want[0], rtol=1e-6)
    for k, action in enumerate(_actions(12, seed=2)):
        got, want = native.step(action), sync.step(action)
        np.testing.assert_allclose(got[0], want[0], rtol=1e-6, err_msg=f"step {k}")
        np.testing.assert_allclose(got[1], want[1], rtol=1e-9, err_msg=f"step {k}")
        np.testing.assert_array_equal(got[2], want[2])
        done = np.logical_or(want[2], want[3])
        if mode is AutoresetMode.DISABLED and done.any():
            native.reset(options={"reset_mask": done.copy()})
            sync.reset(options={"reset_mask": done.copy()})
    sync.close()


@pytest.mark.parametrize("mode", MODES, ids=lambda m: m.name)
def test_record_episode_statistics_counts_every_episode_once(mode):
    venv = vw.RecordEpisodeStatistics(_native(mode), buffer_length=1000)
    venv.reset(seed=0)
    steps, rewards, lengths = 10, [], []
    for action in _actions(steps, seed=3):
        _, reward, term, trunc, info = venv.step(action)
        done = term | trunc
        if done.any():
            rewards += reward[done].tolist()
            np.testing.assert_array_equal(info["_episode"], done)
            np.testing.assert_allclose(info["episode"]["r"][done], reward[done], rtol=1e-12)
            lengths += info["episode"]["l"][done].tolist()
            if mode is AutoresetMode.DISABLED:
                venv.reset(options={"reset_mask": done})
                # The step's mask is intact (the wrapper clears its own copy in a masked reset).
                np.testing.assert_array_equal(info["_episode"], done)
    # Every step ends N real episodes, but in NEXT_STEP mode every other step is reset-only.
    episodes = N * (steps // 2 if mode is AutoresetMode.NEXT_STEP else steps)
    assert venv.episode_count == episodes == len(rewards)
    assert lengths == [1] * episodes and list(venv.length_queue) == lengths
    np.testing.assert_allclose(list(venv.return_queue), rewards, rtol=1e-12)


def test_next_step_matches_single_envs_under_the_seed_rule():
    # Sub-environment i is LaneChangeEnv after reset(seed=s + i), then its unseeded resets.
    venv = _native(AutoresetMode.NEXT_STEP, profile="mobility")
    singles = [LaneChangeEnv(profile="mobility") for _ in range(N)]
    obs, _ = venv.reset(seed=21)
    firsts = [env.reset(seed=21 + i)[0] for i, env in enumerate(singles)]
    np.testing.assert_array_equal(obs, np.array(firsts))
    for k, action in enumerate(_actions(8, seed=4)):
        obs, reward, term, *_ = venv.step(action)
        if k % 2:  # reset-only
            want = [env.reset()[0] for env in singles]
            np.testing.assert_array_equal(obs, np.array(want))
        else:
            for i, env in enumerate(singles):
                _, r, *_ = env.step(action[i])
                assert math.isclose(reward[i], r, rel_tol=1e-12)
