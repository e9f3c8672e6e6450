"""Score an RL Baselines3 Zoo run on the yardstick (its VecNormalize statistics applied).

    .venv/bin/python benchmarks/research/zoo_yardstick.py --run results/zoo/td3/LaneChange-v0_1 --algo td3 --profile comfort

rl_zoo3 saves ``LaneChange-v0.zip`` and, with ``normalize``, ``LaneChange-v0/vecnormalize.pkl``.
Both are pickles that SB3 unpickles: this script executes code from those files, so point it
only at runs you made yourself.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from lc_env.profiles import PROFILES
from planner.agents.config import ALGORITHMS
from planner.arguments import arg, parse
from planner.io import check_output_path, write_json


@dataclass(frozen=True)
class Args:
    """Which zoo run to score, and against which profile."""

    run: str | None = arg(
        None, "the zoo run directory, e.g. logs/td3/LaneChange-v0_1", required=True
    )
    algo: str | None = arg(None, "the run's algorithm", choices=ALGORITHMS, required=True)
    profile: str | None = arg(None, "the profile to score against", choices=PROFILES, required=True)
    json: str | None = arg(None, "write the figures to this JSON file", metavar="FILE")


def main(argv: list[str] | None = None) -> int:
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from planner.agents.envs import ENV_SPEC
    from planner.agents.policy import algorithm_class
    from planner.evaluation.yardstick import yardstick_metrics

    args = parse(Args, argv, __doc__.split("\n", 1)[0])
    if args.json:
        check_output_path("--json", args.json)
    run = Path(args.run)
    model_path = run / "LaneChange-v0.zip"
    if not model_path.is_file():
        found = [z.name for z in sorted(run.glob("*.zip"))]
        raise SystemExit(f"no LaneChange-v0.zip in {run} (found {found})")
    model = algorithm_class(args.algo).load(model_path, device="cpu")
    stats = run / "LaneChange-v0" / "vecnormalize.pkl"
    vecnorm = None
    if stats.is_file():
        dummy = DummyVecEnv([lambda: gym.make(ENV_SPEC, traffic="synthetic")])
        vecnorm = VecNormalize.load(str(stats), dummy)

    class Policy:
        def predict(self, obs, deterministic=True):
            return model.predict(
                obs if vecnorm is None else vecnorm.normalize_obs(obs), None, None, True
            )

    metrics = yardstick_metrics(Policy(), args.profile)
    for key, value in metrics.items():
        print(f"{key:<22} {value:.4f}" if isinstance(value, float) else f"{key:<22} {value}")
    if args.json:
        write_json({"args": asdict(args), "yardstick": metrics}, args.json)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
