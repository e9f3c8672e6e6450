"""The scripts of ``examples/`` run, at a tiny size (ruff checks them with the rest: test_lint)."""

from __future__ import annotations

import runpy
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytest.importorskip("torch")


@pytest.fixture(scope="module")
def cleanrl_ppo():
    return runpy.run_path(str(ROOT / "examples" / "cleanrl_ppo.py"))


@pytest.mark.parametrize(
    "mode, episodes",
    [("SAME_STEP", 96), ("NEXT_STEP", 48), ("DISABLED", 96)],
)
def test_cleanrl_ppo_learns_from_real_transitions_only(cleanrl_ppo, mode, episodes, capsys):
    # 8 envs x 4 steps x 3 updates = 96 steps. In NEXT_STEP mode half of them only reset: the
    # script counts 48 episodes and learns from those 48 transitions alone.
    argv = ["--num-envs", "8", "--num-steps", "4", "--total-timesteps", "96",
            "--autoreset-mode", mode, "--update-epochs", "2"]  # fmt: skip
    out = cleanrl_ppo["main"](argv)
    assert out["episodes"] == out["transitions"] == episodes
    assert -20.0 < out["mean_return"] < 0.0  # every reward of LaneChange-v0 is negative
    assert capsys.readouterr().out.count("iteration ") == 3


def test_cleanrl_ppo_refuses_an_unknown_mode(cleanrl_ppo):
    with pytest.raises(ValueError, match="autoreset_mode must be one of"):
        cleanrl_ppo["parse_args"](["--autoreset-mode", "sometimes"])
