"""Choose the SB3 algorithm and settings by measurement: same budget, same seeds, the yardstick.

    .venv/bin/python benchmarks/research/compare_sb3.py --out results/sb3_comparison
    .venv/bin/python benchmarks/research/compare_sb3.py --study main --profiles comfort --timesteps 5000

Each variant is one :class:`planner.agents.config.Args` change from the defaults, trained for the
same number of environment steps with the same seed(s); the best checkpoint (by validation
reward) is measured on the 2,000 yardstick scenarios. Four studies:

- ``main``: algorithm (SAC, TD3, PPO) × observation normalisation (``bounds`` — the fixed map in
  the policy —, ``vecnormalize`` — SB3's running statistics —, ``none`` — raw SI) on every
  profile;
- ``sac`` / ``td3``: SAC / TD3 settings on comfort: network size, learning rate, reward
  normalisation, exploration noise, batch size;
- ``budget``: PPO at 100k steps and TD3 at 50k (in our run 28 s and 42 s of training).

Run with ``--seeds 0 1 2`` to see the spread between seeds.

Results go to ``OUT.json`` and ``OUT.md`` (a Markdown table), written atomically when the study
ends; while it runs, every finished run is saved to ``OUT.partial.json``, so an interrupted study
keeps what it measured and an earlier ``OUT.json`` stays intact. Wall times depend on the machine's load.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass

from lc_env.profiles import PROFILES
from planner.arguments import arg, parse
from planner.io import atomic_write_text

# Fixed here so that the study reproduces whatever the training defaults become.
BASE = {"eval_freq": 5_000}

STUDIES = {
    "main": [
        {"algo": algo, "obs_norm": norm}
        for algo in ("sac", "td3", "ppo")
        for norm in ("bounds", "vecnormalize", "none")
    ],
    "sac": [
        {"algo": "sac"},
        {"algo": "sac", "net_arch": (32, 32)},
        {"algo": "sac", "net_arch": (256, 256)},
        {"algo": "sac", "learning_rate": 3e-4},
        {"algo": "sac", "obs_norm": "vecnormalize", "norm_reward": True},
    ],
}
STUDIES["td3"] = [
    {"algo": "td3"},
    {"algo": "td3", "net_arch": (32, 32)},
    {"algo": "td3", "net_arch": (256, 256)},
    {"algo": "td3", "learning_rate": 3e-4},
    {"algo": "td3", "action_noise": 0.05},
    {"algo": "td3", "action_noise": 0.3},
    {"algo": "td3", "batch_size": 64},
]
# PPO is ~5x cheaper per step than SAC/TD3 here: give it about their wall time instead.
STUDIES["budget"] = [{"algo": "ppo", "timesteps": 100_000}, {"algo": "td3", "timesteps": 50_000}]
# The leading variants of ``main`` again, for other seeds (run with --seeds 1 2).
STUDIES["seeds"] = [
    {"algo": "td3", "obs_norm": "bounds"},
    {"algo": "td3", "obs_norm": "vecnormalize"},
    {"algo": "sac", "obs_norm": "bounds"},
]
STUDY_PROFILES = {
    "main": PROFILES,
    "sac": ("comfort",),
    "td3": ("comfort",),
    "budget": PROFILES,
    "seeds": PROFILES,
}


def label(change: dict) -> str:
    return ", ".join(
        f"{k}={'x'.join(map(str, v)) if isinstance(v, tuple) else v}" for k, v in change.items()
    )


def run_study(
    study: str, profiles, timesteps: int, seeds, rows: list[dict], out: str | None
) -> list[dict]:
    """Train every variant of ``study``; append a row per run to ``rows`` (saved to OUT.json)."""
    from planner.agents.config import Args as TrainArgs
    from planner.agents.training import train

    for change in STUDIES[study]:
        for profile in profiles:
            for seed in seeds:
                kwargs = {"timesteps": timesteps, **BASE, **change}
                args = TrainArgs(profile=profile, seed=seed, progress=False, **kwargs)
                meta = train(args).metadata
                y = meta["yardstick"]
                row = {
                    "study": study,
                    "variant": label(change),
                    "profile": profile,
                    "seed": seed,
                    "timesteps": args.timesteps,
                    "train_time_s": meta["train_time_s"],
                    **y,
                    "args": args.to_dict(),
                }
                rows.append(row)
                print(
                    f"{row['variant']:<40} {profile:<9} seed {seed}: "
                    f"|dSx| {y['mean_abs_sx_error']:7.2f} m, reward {y['mean_reward']:.4f} "
                    f"(oracle {y['oracle_mean_reward']:.4f}), viol {y['violation_rate']:.1%}, "
                    f"{meta['train_time_s']:.0f} s",
                    flush=True,
                )
                if out is not None:
                    # Progress goes to a side file; OUT.json is replaced only when the study ends,
                    # so an interrupted rerun never wipes the rows of an earlier complete run.
                    atomic_write_text(f"{out}.partial.json", json.dumps(rows, indent=1) + "\n")
    return rows


def markdown(rows: list[dict]) -> str:
    """One line per variant: mean |S_x − S_x*| (m) and reward gap per profile, and wall time
    (the table of :func:`planner.agents.sweep.comparison_table`)."""
    from planner.agents.sweep import comparison_table

    return comparison_table(rows, "variant", "variant")


def render(rows: list[dict]) -> str:
    """A Markdown section per study in ``rows``."""
    parts = []
    for study in dict.fromkeys(r["study"] for r in rows):
        sel = [r for r in rows if r["study"] == study]
        seeds = sorted({r["seed"] for r in sel})
        steps = sorted({r["timesteps"] for r in sel})
        parts.append(
            f"### study `{study}` ({', '.join(map(str, steps))} steps, seeds {seeds})\n\n"
            + markdown(sel)
        )
    return "\n".join(parts)


@dataclass(frozen=True)
class Args:
    """Which studies to run, at which budget, and where the rows go."""

    study: tuple[str, ...] = arg(("main", "sac", "td3"), "studies to run", choices=tuple(STUDIES))
    profiles: tuple[str, ...] | None = arg(
        None, "profiles (default: each study's own)", choices=PROFILES
    )
    timesteps: int = arg(20_000, "environment steps per run (variants may set their own)")
    seeds: tuple[int, ...] = arg((0,), "seeds")
    out: str | None = arg(None, "path stem for OUT.json and OUT.md")
    append: bool = arg(False, "add to the rows already in OUT.json")
    from_json: str | None = arg(None, "only render OUT.md from an earlier run's JSON rows")


def main(argv: list[str] | None = None) -> int:
    ns = parse(Args, argv, "Compare SB3 algorithms/settings on the yardstick.")
    if ns.from_json is not None:
        with open(ns.from_json, encoding="utf-8") as fh:
            rows = json.load(fh)
        text = render(rows)
        print(text)
        if ns.out is not None:
            atomic_write_text(f"{ns.out}.md", text)
        return 0
    if ns.out is not None:
        os.makedirs(os.path.dirname(ns.out) or ".", exist_ok=True)
    rows: list[dict] = []
    if ns.append and ns.out is not None and os.path.exists(f"{ns.out}.json"):
        with open(f"{ns.out}.json", encoding="utf-8") as fh:
            rows = json.load(fh)
    for study in ns.study:
        profiles = ns.profiles or STUDY_PROFILES[study]
        run_study(study, profiles, ns.timesteps, ns.seeds, rows, ns.out)
    text = render(rows)
    print(text)
    if ns.out is not None:
        atomic_write_text(f"{ns.out}.json", json.dumps(rows, indent=1) + "\n")
        atomic_write_text(f"{ns.out}.md", text)
        if os.path.exists(f"{ns.out}.partial.json"):
            os.unlink(f"{ns.out}.partial.json")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
