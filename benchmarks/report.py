"""Regenerate every documented result: run the studies whose numbers the README and ``docs/``
show, write each as ``docs/results/SECTION.json`` with its provenance, and rewrite the docs'
generated blocks and values from those files (``benchmarks/report_render.py``).

    .venv/bin/python benchmarks/report.py                       # everything, into results/report
    .venv/bin/python benchmarks/report.py --only main_study     # one section
    .venv/bin/python benchmarks/report.py --quick               # smoke sizes, into results/report-quick
    .venv/bin/python benchmarks/report.py --list                # the sections and their commands
    .venv/bin/python benchmarks/report.py --publish             # the maintainers' run: docs/ itself

A section is one or more commands of this repository (``lc-planner ...`` or a research
script), run in a scratch directory; its file records the commands, the date, the machine
(cores, CPU model, load average before and after), the library versions, the thread settings
and the wall time beside the numbers. Each command's messages and progress bars show as it
runs (its standard error passes through). Sections that time something (``timing``) run last, one
at a time, after the others, and say so; run them on an otherwise idle machine.

By default everything goes under the ignored ``results/report/``: the section files, the
figures and the README and ``docs/`` pages rendered from them (``pages/``), so a rerun can be
compared with the committed docs without touching them. ``--publish`` writes
``docs/results/``, ``docs/figures/`` and the pages themselves, which is how the committed
numbers are made. ``--quick`` runs every command at a smoke size into
``results/report-quick/`` and renders nothing. A failed command leaves the earlier file of its
section as it was; the others still run, and the exit status is 1.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import report_render  # noqa: E402

from lc_env.validation import require_choice  # noqa: E402
from planner.arguments import arg, parse  # noqa: E402
from planner.io import atomic_write_text, write_json  # noqa: E402
from planner.provenance import machine, versions  # noqa: E402

ROOT = report_render.ROOT
FORMAT_VERSION = 1
THREADS = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
"""Every command runs with one BLAS thread per process (two cores: workers and BLAS threads
would fight); commands that use both cores do it with worker processes."""
EXTRA_LIBRARIES = ("ray", "commonroad-reactive-planner", "rl_zoo3")
"""Recorded beside planner.provenance.LIBRARIES: the optional ones some sections use."""


@dataclass(frozen=True)
class Run:
    """One command of a section. ``{tmp}`` in an argument is the section's scratch directory;
    ``outputs`` maps a key of the section's ``results`` to the JSON file (under ``{tmp}``)
    the command writes."""

    full: tuple[str, ...]
    quick: tuple[str, ...]
    outputs: dict[str, str]
    ok_codes: tuple[int, ...] = (0,)
    stdout: str | None = None
    """Keep the command's standard output as ``results['stdout'][stdout]`` (the scratch
    directory written as ``results``, where a user's run of the documented command writes)."""


@dataclass(frozen=True)
class Section:
    name: str
    what: str
    runs: tuple[Run, ...]
    timing: bool = False
    figures: dict[str, str] = field(default_factory=dict)
    """File under ``{tmp}`` → figure of ``docs/figures/`` it replaces (full runs only)."""


def _script(name: str, *args: str) -> tuple[str, ...]:
    return ("python", f"benchmarks/research/{name}.py", *args)


SECTIONS: tuple[Section, ...] = (
    Section(
        "main_study",
        "the comparison study on 10,000 synthetic scenarios (the main job)",
        (Run(("lc-planner", "benchmark", "--out", "{tmp}/study", "--no-progress"),
             ("lc-planner", "benchmark", "--episodes", "200", "--out", "{tmp}/study",
              "--no-progress"),
             {"summary": "study/summary.json", "run": "study/run.json"}),),
        figures={"study/fig4_representative_case.png": "fig4_representative_case.png",
                 "study/fig5_monte_carlo.png": "fig5_monte_carlo.png"},
    ),
    Section(
        "datasets",
        "the three training datasets: rows, feasible share, mean speed",
        (Run(_script("dataset_summary", "--json", "{tmp}/d.json"),
             _script("dataset_summary", "--json", "{tmp}/d.json"),
             {"datasets": "d.json"}),
         Run(("lc-planner", "datasets", "--out", "{tmp}/csv", "--plot", "{tmp}/datasets.png"),
             ("lc-planner", "datasets", "--out", "{tmp}/csv", "--plot", "{tmp}/datasets.png"),
             {}, stdout="datasets")),
        figures={"datasets.png": "datasets.png"},
    ),
    Section(
        "render_example",
        "the README's closed-loop lane change (planner-pcomf-plus, highway seed 4) and the frames",
        (Run(("lc-planner", "render", "--policy", "planner-pcomf-plus", "--seed", "4", "--out",
              "{tmp}/lane_change.gif"),
             ("lc-planner", "render", "--policy", "planner-pcomf-plus", "--seed", "4", "--out",
              "{tmp}/lane_change.gif"),
             {}, stdout="render"),
         Run(_script("render_frames", "--out", "{tmp}/frames"),
             _script("render_frames", "--out", "{tmp}/frames"),
             {}, stdout="frames")),
        figures={"lane_change.gif": "lane_change.gif",
                 "frames/highway_frame.png": "highway_frame.png",
                 "frames/synthetic_frame.png": "synthetic_frame.png"},
    ),
    Section(
        "scenarios",
        "the scenario sources side by side, and their distribution figure",
        (Run(_script("scenario_summary", "--json", "{tmp}/s.json", "--plot", "{tmp}/s.png"),
             _script("scenario_summary", "--n", "50", "--json", "{tmp}/s.json"),
             {"scenarios": "s.json"}),),
        figures={"s.png": "highway_scenarios.png"},
    ),
    Section(
        "realism",
        "real drivers' lane changes (CommonRoad NGSIM US-101) against every policy",
        (Run(_script("realism", "--json", "{tmp}/r.json"),
             _script("realism", "--bootstrap", "200", "--json", "{tmp}/r.json"),
             {"realism": "r.json"}),),
    ),
    Section(
        "peer_control",
        "commonroad-control's PID and MPC beside our tracking controller on the same paths",
        (Run(_script("peer_control", "--json", "{tmp}/c.json"),
             _script("peer_control", "--quick", "--json", "{tmp}/c.json"),
             {"peer_control": "c.json"}),),
        timing=True,  # it reports wall times per lane change beside the figures
    ),
    Section(
        "closed_loop",
        "collisions of constant-speed-safe lane changes when highway traffic reacts",
        (Run(_script("closed_loop", "--n", "300", "--json", "{tmp}/c.json"),
             _script("closed_loop", "--n", "5", "--json", "{tmp}/c.json"),
             {"closed_loop": "c.json"}),),
    ),
    Section(
        "study_targets",
        "the gated planners' targets on the main study and the representative case",
        (Run(_script("study_targets", "--json", "{tmp}/targets.json"),
             _script("study_targets", "--episodes", "200", "--json", "{tmp}/targets.json"),
             {"targets": "targets.json"}, ok_codes=(0, 1)),),
    ),
    Section(
        "highway_study",
        "the comparison study on 10,000 highway-env scenarios",
        (Run(("lc-planner", "benchmark", "--traffic", "highway", "--workers", "2", "--out",
              "{tmp}/study", "--no-figures"),
             ("lc-planner", "benchmark", "--traffic", "highway", "--episodes", "20",
              "--out", "{tmp}/study", "--no-figures", "--no-progress"),
             {"summary": "study/summary.json", "run": "study/run.json"}),),
    ),
    Section(
        "planner_targets",
        "the shipped planners' accuracy targets on fresh draws",
        (Run(_script("planner_targets", "--json", "{tmp}/targets.json"),
             _script("planner_targets", "--n-random", "500", "--json", "{tmp}/targets.json"),
             {"targets": "targets.json"}),),
    ),
    Section(
        "peer_comparison",
        "the CommonRoad reactive planner beside every policy, both families",
        (Run(_script("peer_comparison", "--json", "{tmp}/peer.json", "--figure",
                     "{tmp}/peer_comparison.png"),
             _script("peer_comparison", "--episodes", "4", "--json", "{tmp}/peer.json",
                     "--no-progress"),
             {"peer": "peer.json"}),),
        figures={"peer_comparison.png": "peer_comparison.png"},
    ),
    Section(
        "personalize_records",
        "personalization from records: P heads x gates x record counts on synthetic drivers",
        (Run(_script("personalize_synthetic", "--sizes", "30", "100", "300", "1000",
                     "--heads", "physics", "residual", "linear",
                     "--gates", "density-ratio", "error-winner", "--json", "{tmp}/p.json"),
             _script("personalize_synthetic", "--sizes", "30", "--seeds", "0",
                     "--eval-n", "100", "--max-epochs", "5", "--json", "{tmp}/p.json"),
             {"grid": "p.json"}),),
    ),
    Section(
        "personalize_example",
        "the worked example: a synthetic driver's 300 records, personalized",
        (Run(("python", "-c", "import sys; from planner.personalization import synthetic_driver; "
              "synthetic_driver(300, seed=0).to_csv(sys.argv[1])", "{tmp}/driver.csv"),
             ("python", "-c", "import sys; from planner.personalization import synthetic_driver; "
              "synthetic_driver(300, seed=0).to_csv(sys.argv[1])", "{tmp}/driver.csv"),
             {}),
         Run(("lc-planner", "personalize", "--data", "{tmp}/driver.csv", "--out",
              "{tmp}/my-planner", "--base", "planner-pcomf"),
             ("lc-planner", "personalize", "--data", "{tmp}/driver.csv", "--out",
              "{tmp}/my-planner", "--base", "planner-pcomf", "--max-epochs", "5"),
             {"report": "my-planner/report.json"}, stdout="personalize")),
        figures={"my-planner/gate_region.png": "personalize-gate-region.png"},
    ),
    Section(
        "sb3_defaults",
        "SB3 PPO, SAC and TD3 with SB3's default hyperparameters on the scaled observation",
        (Run(_script("sb3_defaults", "--json", "{tmp}/defaults.json"),
             _script("sb3_defaults", "--steps", "300", "--yardstick", "50",
                     "--json", "{tmp}/defaults.json"),
             {"defaults": "defaults.json"}),
         Run(_script("sb3_defaults", "--algos", "ppo", "--steps", "40000", "--curve", "10000",
                     "--json", "{tmp}/ppo_40k.json"),
             _script("sb3_defaults", "--algos", "ppo", "--steps", "600", "--yardstick", "50",
                     "--json", "{tmp}/ppo_40k.json"),
             {"ppo_40k": "ppo_40k.json"}),
         Run(_script("sb3_defaults", "--algos", "ppo", "--seed", "1",
                     "--json", "{tmp}/ppo_seed1.json"),
             _script("sb3_defaults", "--algos", "ppo", "--seed", "1", "--steps", "300",
                     "--yardstick", "50", "--json", "{tmp}/ppo_seed1.json"),
             {"ppo_seed1": "ppo_seed1.json"}),
         Run(_script("sb3_defaults", "--algos", "ppo", "--steps", "40000", "--seed", "1",
                     "--json", "{tmp}/ppo_40k_seed1.json"),
             _script("sb3_defaults", "--algos", "ppo", "--steps", "600", "--seed", "1",
                     "--yardstick", "50", "--json", "{tmp}/ppo_40k_seed1.json"),
             {"ppo_40k_seed1": "ppo_40k_seed1.json"})),
    ),
    Section(
        "sb3_agents",
        "the shipped SB3 agents on the 2,000-scenario yardstick",
        (Run(_script("sb3_report", "--out", "{tmp}/agents", "--figure", "{tmp}/curves.png"),
             _script("sb3_report", "--out", "{tmp}/agents"),
             {"agents": "agents.json"}),),
        figures={"curves.png": "sb3_learning_curves.png"},
    ),
    Section(
        "family_comparison",
        "the cubic and the quintic on the same scenarios",
        (Run(_script("family_comparison", "--json", "{tmp}/f.json"),
             _script("family_comparison", "--episodes", "100", "--json", "{tmp}/f.json"),
             {"families": "f.json"}),),
    ),
    Section(
        "gate_variants",
        "every shipped gated planner with its gate refitted several ways",
        (Run(_script("gate_variants", "--json", "{tmp}/g.json"),
             _script("gate_variants", "--episodes", "200", "--json", "{tmp}/g.json"),
             {"variants": "g.json"}),),
    ),
    Section(
        "quintic_benchmarks",
        "Benchmarks 1-3 trained on the quintic's optimum against the shipped cubic ones",
        (Run(("lc-planner", "train", "--models", "benchmark-1", "benchmark-2", "benchmark-3",
              "--family", "quintic", "--out", "{tmp}/models"),
             ("lc-planner", "train", "--models", "benchmark-1", "benchmark-2", "benchmark-3",
              "--family", "quintic", "--out", "{tmp}/models", "--no-progress",
              "--n-baseline", "400", "--n-comfort", "200", "--n-mobility", "200",
              "--max-epochs", "3"),
             {}),
         Run(_script("quintic_benchmarks", "--models", "{tmp}/models", "--json", "{tmp}/q.json"),
             _script("quintic_benchmarks", "--models", "{tmp}/models", "--episodes", "100",
                     "--json", "{tmp}/q.json"),
             {"benchmarks": "q.json"})),
    ),
    Section(
        "sb3_comparison",
        "SB3 algorithms and settings at the same budget on the yardstick",
        (Run(_script("compare_sb3", "--study", "main", "sac", "td3", "budget", "--out",
                     "{tmp}/c"),
             _script("compare_sb3", "--study", "seeds", "--profiles", "comfort",
                     "--timesteps", "1100", "--out", "{tmp}/c"),
             {}),
         Run(_script("compare_sb3", "--study", "seeds", "--seeds", "1", "2", "--append",
                     "--out", "{tmp}/c"),
             _script("compare_sb3", "--study", "seeds", "--seeds", "1", "--profiles", "comfort",
                     "--timesteps", "1100", "--append", "--out", "{tmp}/c"),
             {"rows": "c.json"})),
    ),
    Section(
        "zoo",
        "RL Baselines3 Zoo training TD3 with the shipped module, scored on the yardstick",
        (Run(("python", "-m", "rl_zoo3.train", "--algo", "td3", "--env", "LaneChange-v0",
              "--gym-packages", "lc_env", "--conf-file", "planner.agents.zoo.td3",
              "--num-threads", "1", "--seed", "0", "-f", "{tmp}/zoo"),
             ("python", "-m", "rl_zoo3.train", "--algo", "td3", "--env", "LaneChange-v0",
              "--gym-packages", "lc_env", "--conf-file", "planner.agents.zoo.td3",
              "--num-threads", "1", "--seed", "0", "-n", "300", "-f", "{tmp}/zoo"),
             {}),
         Run(_script("zoo_yardstick", "--run", "{tmp}/zoo/td3/LaneChange-v0_1", "--algo", "td3",
                     "--profile", "comfort", "--json", "{tmp}/y.json"),
             _script("zoo_yardstick", "--run", "{tmp}/zoo/td3/LaneChange-v0_1", "--algo", "td3",
                     "--profile", "comfort", "--json", "{tmp}/y.json"),
             {"yardstick": "y.json"})),
    ),
    Section(
        "kill_study",
        "lc-planner benchmark killed at random moments: never a broken output",
        (Run(_script("kill_study", "--kills", "50", "--delay", "3", "10", "--json",
                     "{tmp}/k.json"),
             _script("kill_study", "--kills", "2", "--episodes", "2000", "--json",
                     "{tmp}/k.json"),
             {"kills": "k.json"}),),
    ),
    Section(
        "record_reading_memory",
        "peak memory of reading a 10^6-row record CSV",
        (Run(_script("record_reading_memory", "--json", "{tmp}/m.json"),
             _script("record_reading_memory", "--rows", "1000", "--json", "{tmp}/m.json"),
             {"memory": "m.json"}),),
        timing=True,
    ),
    Section(
        "artifact_provenance",
        "what produced each shipped artifact; three retrained by their recorded command",
        (Run(_script("artifact_provenance", "--retrain", "benchmark-2", "benchmark-3-driven",
                     "sb3-comfort", "--json", "{tmp}/a.json"),
             _script("artifact_provenance", "--json", "{tmp}/a.json"),
             {"artifacts": "a.json"}, ok_codes=(0, 1)),),
    ),
    Section(
        "planner_training_speed",
        "seconds per stage-1 epoch with one and two torch threads",
        (Run(_script("planner_training_speed", "--epochs", "3", "--threads", "1", "2",
                     "--json", "{tmp}/t.json"),
             _script("planner_training_speed", "--epochs", "1", "--threads", "1", "2",
                     "--rows", "500", "--json", "{tmp}/t.json"),
             {"speed": "t.json"}),),
        timing=True,
    ),
    Section(
        "perf",
        "the performance harness (planning, environments, start-up)",
        (Run(("lc-planner", "perf", "--json", "{tmp}/perf.json"),
             ("lc-planner", "perf", "--quick", "--json", "{tmp}/perf.json"),
             {"perf": "perf.json"}),),
        timing=True,
    ),
    Section(
        "plan_batch_memory",
        "peak working memory of one plan_batch call on 10^7 scenarios",
        (Run(_script("plan_batch_memory", "--json", "{tmp}/m.json"),
             _script("plan_batch_memory", "--rows", "20000", "--json", "{tmp}/m.json"),
             {"memory": "m.json"}),),
        timing=True,
    ),
    Section(
        "planning_spread",
        "the harness's planning pass repeated: every run's ratios",
        (Run(_script("planning_spread", "--json", "{tmp}/spread.json"),
             _script("planning_spread", "--runs", "2", "--scenarios", "500",
                     "--single-calls", "100", "--repeat", "1", "--json", "{tmp}/spread.json"),
             {"spread": "spread.json"}),),
        timing=True,
    ),
    Section(
        "vector_env_speed",
        "the native vector env's episodes/s against the single env",
        (Run(_script("vector_env_speed", "--json", "{tmp}/v.json"),
             _script("vector_env_speed", "--num-envs", "64", "--steps", "5", "--single", "200",
                     "--repeat", "1", "--json", "{tmp}/v.json"),
             {"speed": "v.json"}, ok_codes=(0, 1)),),
        timing=True,
    ),
    Section(
        "tracking_targets",
        "planned against driven lane changes on the ST model (BMW 320i), and the tracking's speed",
        (Run(_script("tracking_targets", "--json", "{tmp}/t.json"),
             _script("tracking_targets", "--quick", "--json", "{tmp}/t.json"),
             {"targets": "t.json"}, ok_codes=(0, 1)),),
        timing=True,
    ),
    Section(
        "driven_optimum",
        "where the optimum of the driven lane change leaves the closed form, and the "
        "monotonicity its search relies on",
        (Run(_script("driven_optimum", "--json", "{tmp}/o.json"),
             _script("driven_optimum", "--quick", "--json", "{tmp}/o.json"),
             {"optimum": "o.json"}),),
    ),
    Section(
        "tracked_datasets",
        "the three datasets labelled by the driven lane change's optimum (cubic, 0.1 s "
        "steering lag): label time with one and two worker processes",
        tuple(Run(("lc-planner", "datasets", "--tracking", "st", "--actuator-lag", "0.1",
                   "--workers", w, "--out", f"{{tmp}}/w{w}"),
                  ("lc-planner", "datasets", "--tracking", "st", "--actuator-lag", "0.1",
                   "--profiles", "mobility", "--n", "50", "--workers", w, "--out",
                   f"{{tmp}}/w{w}"),
                  {}, stdout=f"workers_{w}") for w in ("1", "2")),
        timing=True,
    ),
    Section(
        "driven_planners",
        "planners trained on the driven lane change's optimum (cubic, 0.1 s steering lag) "
        "against today's, the closed form and the tracked optimum, all driven",
        # The shipped driven planners (trained by their catalog command, not here).
        (Run(_script("driven_planners", "--json", "{tmp}/p.json"),
             _script("driven_planners", "--episodes", "200", "--repeat", "1", "--json",
                     "{tmp}/p.json"),
             {"planners": "p.json"}, ok_codes=(0, 1)),),
        timing=True,
    ),
    Section(
        "driven_study",
        "every policy's planned against driven lane changes by speed, both families, lags 0 and "
        "0.1 s, and the main job's time with --tracking st",
        (Run(_script("driven_study", "--json", "{tmp}/d.json", "--figure",
                     "{tmp}/planned_vs_driven.png"),
             _script("driven_study", "--quick", "--json", "{tmp}/d.json"),
             {"driven": "d.json"}, ok_codes=(0, 1)),),
        timing=True,
        figures={"planned_vs_driven.png": "planned_vs_driven.png"},
    ),
    Section(
        "study_scaling",
        "sharded studies: speed-up with workers and Ray, memory of a 10^6-episode study",
        (Run(_script("study_scaling", "--json", "{tmp}/s.json"),
             _script("study_scaling", "--highway-episodes", "20", "--synthetic-episodes",
                     "2000", "--no-ray", "--no-parquet", "--json", "{tmp}/s.json"),
             {"scaling": "s.json"}),),
        timing=True,
    ),
)  # fmt: skip
BY_NAME = {s.name: s for s in SECTIONS}


@dataclass(frozen=True)
class Args:
    """Which sections to run, and at which size."""

    only: tuple[str, ...] = arg((), "run these sections only (default: all)", metavar="SECTION")
    quick: bool = arg(False, "smoke sizes (not the documented numbers)")
    publish: bool = arg(False, "write docs/results, docs/figures and the pages themselves "
                        "(the maintainers' run; changes tracked files)")  # fmt: skip
    out: str | None = arg(None, "results directory (default: results/report, "
                          "results/report-quick with --quick, docs/results with --publish)",
                          metavar="DIR")  # fmt: skip
    render_only: bool = arg(False, "run nothing: render the pages from the results files")
    list: bool = arg(False, "list the sections and their commands, and exit")

    def __post_init__(self) -> None:
        for name in self.only:
            require_choice("only", name, tuple(BY_NAME))
        if self.out is not None and Path(self.out).exists() and not Path(self.out).is_dir():
            raise ValueError(f"out must be a directory, got the file {self.out!r}")
        if self.quick and self.publish:
            raise ValueError("--quick numbers are not the documented ones: not with --publish")


def _argv(words: tuple[str, ...], tmp: Path) -> list[str]:
    """A section's command with its program resolved in this interpreter's environment."""
    bin_dir = Path(sys.executable).parent
    program = {"python": sys.executable, "lc-planner": str(bin_dir / "lc-planner")}
    argv = [w.replace("{tmp}", str(tmp)) for w in words]
    return [program.get(argv[0], argv[0]), *argv[1:]]


def _shown(words: tuple[str, ...]) -> str:
    """The command as the docs write it (from the repository root, after the setup)."""
    head = {"python": ".venv/bin/python", "lc-planner": ".venv/bin/lc-planner"}
    return shlex.join(
        [head.get(words[0], words[0]), *(w.replace("{tmp}", "TMP") for w in words[1:])]
    )


def run_section(section: Section, quick: bool, out_dir: Path, figures_dir: Path | None) -> dict:
    """Run ``section``'s commands and write ``out_dir/NAME.json`` and its figures into
    ``figures_dir`` (None: none, as for a quick run); raise RuntimeError if a command fails
    (the earlier files are left as they were)."""
    env = {**os.environ, **THREADS, "PYTHONHASHSEED": "0"}
    started = datetime.now(timezone.utc)
    load_before = os.getloadavg()
    t0 = time.perf_counter()
    results: dict = {}
    commands, run_seconds = [], []
    with tempfile.TemporaryDirectory(prefix=f"report-{section.name}-") as work:
        tmp = Path(work)
        for run in section.runs:
            words = run.quick if quick else run.full
            commands.append(_shown(words))
            print(f"[{section.name}] {_shown(words)}", flush=True)
            t_run = time.perf_counter()
            # stdout is kept (some sections record it); stderr passes through, so a long
            # command's progress bars and its error messages show as it runs.
            res = subprocess.run(_argv(words, tmp), cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                 text=True)  # fmt: skip
            run_seconds.append(round(time.perf_counter() - t_run, 1))
            if res.returncode not in run.ok_codes:
                tail = res.stdout.strip().splitlines()[-5:]
                raise RuntimeError(
                    f"{section.name}: exit {res.returncode}: {_shown(words)}\n" + "\n".join(tail)
                )
            for key, rel in run.outputs.items():
                results[key] = json.loads((tmp / rel).read_text(encoding="utf-8"))
            if run.stdout is not None:
                results.setdefault("stdout", {})[run.stdout] = res.stdout.replace(
                    str(tmp), "results"
                )
        doc = {
            "format_version": FORMAT_VERSION,
            "section": section.name,
            "what": section.what,
            "quick": quick,
            "commands": commands,
            "date": started.isoformat(timespec="seconds"),
            "wall_seconds": round(time.perf_counter() - t0, 1),
            "run_seconds": run_seconds,
            "machine": machine()
            | {
                "load_before": [round(x, 2) for x in load_before],
                "load_after": [round(x, 2) for x in os.getloadavg()],
            },  # fmt: skip
            "threads": {k: env[k] for k in THREADS},
            "versions": versions(EXTRA_LIBRARIES),
            "results": results,
        }
        out_dir.mkdir(parents=True, exist_ok=True)
        write_json(doc, out_dir / f"{section.name}.json")
        if figures_dir is not None:
            figures_dir.mkdir(parents=True, exist_ok=True)
            for rel, figure in section.figures.items():
                if (tmp / rel).is_file():
                    dest = figures_dir / figure
                    staged = dest.with_name(dest.name + ".report.tmp")
                    shutil.copyfile(tmp / rel, staged)
                    os.replace(staged, dest)
    return doc


def render_docs(results_dir: Path, pages_dir: Path | None) -> list[str]:
    """Render every page's generated text from ``results_dir`` (sections it lacks from the
    committed ``docs/results/``); rewrite the pages in place (``pages_dir`` None) or write the
    rendered pages under ``pages_dir``. The pages that differ from the committed ones."""
    results = report_render.Results(results_dir, fallback=report_render.RESULTS)
    changed = []
    for page in report_render.pages():
        text = page.read_text(encoding="utf-8")
        new = report_render.render_text(text, results)
        rel = page.relative_to(ROOT)
        if new != text:
            changed.append(rel.as_posix())
        if pages_dir is None:
            if new != text:
                atomic_write_text(page, new)
        else:
            (pages_dir / rel).parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(pages_dir / rel, new)
    return changed


def main(argv: list[str] | None = None) -> int:
    args = parse(Args, argv, __doc__.split("\n\n")[0])
    chosen = [BY_NAME[n] for n in args.only] if args.only else list(SECTIONS)
    if args.list:
        for s in chosen:
            print(f"{s.name}{' (timing)' if s.timing else ''}: {s.what}")
            for run in s.runs:
                print("   ", _shown(run.quick if args.quick else run.full))
        return 0
    default = ("docs/results" if args.publish else
               "results/report-quick" if args.quick else "results/report")  # fmt: skip
    out_dir = Path(args.out).resolve() if args.out else ROOT / default
    figures_dir = ROOT / "docs" / "figures" if args.publish else out_dir / "figures"
    failed = []
    if not args.render_only:
        # Timing sections last, so the others do not load the machine while they measure.
        for section in sorted(chosen, key=lambda s: s.timing):
            try:
                doc = run_section(section, args.quick, out_dir, None if args.quick else figures_dir)
                print(f"[{section.name}] wrote {out_dir / section.name}.json "
                      f"({doc['wall_seconds']:.0f} s)", flush=True)  # fmt: skip
            except RuntimeError as exc:
                failed.append(section.name)
                print(f"error: {exc}", file=sys.stderr, flush=True)
    if not args.quick:
        try:
            pages_dir = None if args.publish else out_dir / "pages"
            changed = render_docs(out_dir, pages_dir)
        except ValueError as exc:  # a page names a section or field no file has
            print(f"error: the docs cannot be rendered: {exc}", file=sys.stderr)
            return 1
        where = "rewrote" if args.publish else f"rendered into {out_dir / 'pages'}; differs:"
        print(where, ", ".join(changed) if changed else "(no page changed)")
    if failed:
        print(f"failed: {', '.join(failed)} (their earlier results are unchanged)",
              file=sys.stderr)  # fmt: skip
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
