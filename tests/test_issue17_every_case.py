"""Every case of issue 17's "What is wrong today", one parameter each (its target: each answered
with one line and exit 2, or a ``ValueError`` naming the field, with nothing written).

The cases run small here; the kill rounds at scale are ``benchmarks/research/kill_study.py``
and the memory bounds ``benchmarks/research/plan_batch_memory.py`` and
``benchmarks/research/study_scaling.py``. Other test files probe the same areas in more depth;
this one is the checklist.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from safetensors.numpy import load as st_load
from safetensors.numpy import save as st_save

import planner
from planner.catalog import PRETRAINED_DIR
from planner.cli import main
from planner.io import OUTPUT_MARKER, claim_output, release_output, sha256_hex, write_manifest
from planner.personalization.synthetic import synthetic_driver

PY = sys.executable
FAST = ["--policies", "oracle-comfort", "benchmark-1", "--no-figures", "--no-progress"]


@pytest.fixture()
def ctx(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return Ctx(tmp_path, capsys)


class Ctx:
    """What a case needs: a scratch directory and the CLI's stderr."""

    def __init__(self, tmp: Path, capsys) -> None:
        self.tmp, self.capsys = tmp, capsys

    def tree(self) -> list[str]:
        return sorted(str(p.relative_to(self.tmp)) for p in self.tmp.rglob("*"))

    def refused(self, argv: list[str], needle: str) -> str:
        """The command exits 2 with one stderr line holding ``needle`` and writes nothing."""
        before = self.tree()
        self.capsys.readouterr()
        assert main(argv) == 2
        err = self.capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0], err
        assert self.tree() == before, "the failed command wrote or removed something"
        return err[0]

    def refused_rows(self, argv: list[str], head: str, n_rows: int) -> list[str]:
        """Refused input records: a header line holding ``head``, then one line per bad row
        (at most 50, then a count), exit 2, nothing written."""
        before = self.tree()
        self.capsys.readouterr()
        assert main(argv) == 2
        err = self.capsys.readouterr().err.strip().splitlines()
        assert head in err[0], err
        assert len(err) == 1 + min(n_rows, 50) + (n_rows > 50), err[:3]
        assert self.tree() == before, "the failed command wrote or removed something"
        return err

    def planner_copy(self) -> Path:
        dst = self.tmp / "planner-pcomf"
        shutil.copytree(PRETRAINED_DIR / "planner-pcomf", dst)
        return dst

    def driver_csv(self) -> Path:
        path = self.tmp / "driver.csv"
        synthetic_driver(40, seed=5).to_csv(path)
        return path


def _edit_planner(d: Path, change, reseal: bool = True) -> None:
    meta = json.loads((d / "planner.json").read_text())
    change(meta)
    (d / "planner.json").write_text(json.dumps(meta))
    if reseal:  # as someone who means the edit: the manifest then matches
        write_manifest(d, ("planner.json", "weights.safetensors"))


def _edit_weights(d: Path, change) -> None:
    """Change the tensors and record them everywhere (planner.json and the manifest), as
    someone who means the edit would."""
    w = st_load((d / "weights.safetensors").read_bytes())
    change(w)
    blob = st_save(w)
    (d / "weights.safetensors").write_bytes(blob)

    def record(m):
        m["weights"]["sha256"] = sha256_hex(blob)
        m["weights"]["tensors"] = {k: list(v.shape) for k, v in sorted(w.items())}

    _edit_planner(d, record)


def _load_refused(d: Path, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        planner.load(d)


# -- code execution from an agent directory ------------------------------------------------


def _crafted_agent(c: Ctx):
    from tests.test_agent_artifact_safety import _crafted_v1_agent

    return _crafted_v1_agent(c.tmp)


def case_payload_through_load(c: Ctx) -> None:
    agent, marker = _crafted_agent(c)
    _load_refused(agent, "import_sb3_zip_executing_its_code")
    assert not marker.exists()


def case_payload_through_plan(c: Ctx) -> None:
    agent, marker = _crafted_agent(c)
    c.refused(["plan", "--model", str(agent)], "never loaded implicitly")
    assert not marker.exists()


def case_payload_through_personalize(c: Ctx) -> None:
    agent, marker = _crafted_agent(c)
    data = c.driver_csv()
    c.refused(["personalize", "--base", str(agent), "--data", str(data), "--out", "p"],
              "is an SB3 agent")  # fmt: skip
    assert not marker.exists()


# -- planner artifacts ---------------------------------------------------------------------


def case_tau_edited(c: Ctx) -> None:
    d = c.planner_copy()
    _edit_planner(d, lambda m: m.__setitem__("tau", 0.9), reseal=False)
    _load_refused(d, "checksum mismatch|but the artifact lists")


def case_scaler_centre_edited(c: Ctx) -> None:
    d = c.planner_copy()

    def change(m):
        m["input_scaler"]["center"][0] += 1.0

    _edit_planner(d, change, reseal=False)
    _load_refused(d, "checksum mismatch|but the artifact lists")


def case_tiny_scale_gives_nan(c: Ctx) -> None:
    d = c.planner_copy()

    def change(m):
        m["input_scaler"]["scale"] = [1e-308, 1.0, 1.0]

    _edit_planner(d, change)  # resealed: only the value checks stand in the way
    _load_refused(d, "overflow")


def case_deeply_nested_json(c: Ctx) -> None:
    d = c.planner_copy()
    (d / "planner.json").write_text("[" * 200_000 + "]" * 200_000)
    write_manifest(d, ("planner.json", "weights.safetensors"))
    _load_refused(d, "planner.json")


def case_weights_symlinked_outside(c: Ctx) -> None:
    d = c.planner_copy()
    outside = c.tmp / "outside.safetensors"
    os.replace(d / "weights.safetensors", outside)
    (d / "weights.safetensors").symlink_to(outside)
    _load_refused(d, "symbolic link")


def case_weights_of_3_gb(c: Ctx) -> None:
    d = c.planner_copy()
    with open(d / "weights.safetensors", "r+b") as fh:  # sparse: never read
        fh.truncate(3 * 2**30)
    _load_refused(d, "bytes, but the artifact lists")


def case_int32_weights(c: Ctx) -> None:
    d = c.planner_copy()
    _edit_weights(d, lambda w: w.__setitem__("head_b.bias", np.array([1], np.int32)))
    _load_refused(d, "not float32")


def case_float16_weights(c: Ctx) -> None:
    d = c.planner_copy()
    _edit_weights(d, lambda w: w.__setitem__("head_b.bias", w["head_b.bias"].astype(np.float16)))
    _load_refused(d, "not float32")


def case_extra_tensor(c: Ctx) -> None:
    d = c.planner_copy()
    _edit_weights(d, lambda w: w.__setitem__("stowaway", np.zeros(3, np.float32)))
    _load_refused(d, "does not use")


def case_format_version_true(c: Ctx) -> None:
    d = c.planner_copy()
    _edit_planner(d, lambda m: m.__setitem__("format_version", True))
    _load_refused(d, "format version True")


def case_tau_as_text(c: Ctx) -> None:
    d = c.planner_copy()
    _edit_planner(d, lambda m: m.__setitem__("tau", "0.5"))
    _load_refused(d, "tau")


def case_huge_member_in_agent_zip(c: Ctx) -> None:
    # Agents are no longer zips: a directory holding only a model.zip (of any size) is
    # refused without opening it.
    agent = c.tmp / "agent"
    agent.mkdir()
    with open(agent / "model.zip", "wb") as fh:
        fh.truncate(1_500_000_000)
    _load_refused(agent, "not a planner artifact")


# -- outputs --------------------------------------------------------------------------------


def _strays(parent: Path, name: str) -> list[str]:
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(f".{name}."))


def _bench(out: Path, episodes: int) -> list[str]:
    return [PY, "-m", "planner.cli", "benchmark", "--episodes", str(episodes), "--out", str(out),
            *FAST]  # fmt: skip


def _complete(out: Path) -> None:
    json.loads((out / "summary.json").read_text())
    marker = json.loads((out / OUTPUT_MARKER).read_text())
    assert set(marker["files"]) == {p.name for p in out.iterdir() if p.name != OUTPUT_MARKER}


def _killed_run(c: Ctx, sig: int) -> None:
    out = c.tmp / "D"
    subprocess.run(_bench(out, 20), check=True, capture_output=True)
    proc = subprocess.Popen(_bench(out, 400_000), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.monotonic() + 60  # until its temporary result exists: it is writing
    while time.monotonic() < deadline and not any(
        p.name.startswith(".D.lc-tmp-") for p in c.tmp.iterdir()
    ):
        time.sleep(0.05)
    time.sleep(0.3)
    proc.send_signal(sig)
    proc.wait(timeout=60)
    _complete(out)  # the previous result, whole
    subprocess.run(_bench(out, 20), check=True, capture_output=True)
    _complete(out)
    assert _strays(c.tmp, "D") == []  # the killed run's temporaries are gone


def case_sigkill_leaves_partial_directory(c: Ctx) -> None:
    _killed_run(c, signal.SIGKILL)


def case_sigterm_leaves_partial_directory(c: Ctx) -> None:
    _killed_run(c, signal.SIGTERM)


def case_kill_between_the_renames(c: Ctx) -> None:
    from planner.io import atomic_directory

    out = c.tmp / "D"
    with atomic_directory(out, "benchmark") as d:
        (d / "a.txt").write_text("old")
    # The replace is one RENAME_EXCHANGE now: there is no "between". Die right after it.
    script = (
        "import os; from planner.io import atomic as a\n"
        "real = a._renameat2\n"
        "def exchange(src, dst, flags):\n"
        "    done = real(src, dst, flags)\n"
        "    os._exit(9)\n"
        "a._renameat2 = exchange\n"
        f"with a.atomic_directory({str(out)!r}, 'benchmark') as d:\n"
        "    (d / 'a.txt').write_text('new')\n"
    )
    assert subprocess.run([PY, "-c", script]).returncode == 9
    assert (out / "a.txt").read_text() == "new"  # never absent: the new result, whole
    assert _strays(c.tmp, "D") != []  # the old one, set aside
    with atomic_directory(out, "benchmark") as d:
        (d / "a.txt").write_text("third")
    assert (out / "a.txt").read_text() == "third" and _strays(c.tmp, "D") == []


def case_two_runs_into_one_out(c: Ctx) -> None:
    out = c.tmp / "D"
    claim_output("--out", out, "dir", "benchmark")  # another run holds it
    try:
        p = subprocess.run(_bench(out, 20), capture_output=True, text=True, timeout=120)
    finally:
        release_output(out)
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "is being written by another" in lines[0]


def case_out_is_a_fifo(c: Ctx) -> None:
    os.mkfifo(c.tmp / "f")
    c.refused(["scenarios", "--traffic", "synthetic", "--n", "3", "--out", "f"], "--out")


def case_out_is_a_device(c: Ctx) -> None:
    c.refused(["scenarios", "--traffic", "synthetic", "--n", "3", "--out", "/dev/null"], "--out")
    assert Path("/dev/null").is_char_device()


def case_benchmark_into_a_model_directory(c: Ctx) -> None:
    shutil.copytree(PRETRAINED_DIR / "benchmark-3", c.tmp / "benchmark-3")
    c.refused(["benchmark", "--episodes", "5", "--out", "benchmark-3", *FAST], "planner")


def case_a_users_file_in_an_output(c: Ctx) -> None:
    assert main(["benchmark", "--episodes", "5", "--out", "D", *FAST]) == 0
    (c.tmp / "D" / "notes.txt").write_text("mine")
    c.refused(["benchmark", "--episodes", "5", "--out", "D", *FAST], "notes.txt")
    assert (c.tmp / "D" / "notes.txt").read_text() == "mine"


def case_out_is_a_symlink(c: Ctx) -> None:
    (c.tmp / "real").mkdir()
    (c.tmp / "link").symlink_to(c.tmp / "real")
    c.refused(["benchmark", "--episodes", "5", "--out", "link", *FAST], "symbolic link")


def case_out_is_a_dangling_symlink(c: Ctx) -> None:
    (c.tmp / "link").symlink_to(c.tmp / "nowhere")
    c.refused(["benchmark", "--episodes", "5", "--out", "link", *FAST], "symbolic link")


def case_plot_name_too_long(c: Ctx) -> None:
    c.refused(["datasets", "--n", "20", "--out", "new/ds", "--plot", "new/" + "p" * 300 + ".png"],
              "--plot")  # fmt: skip


def case_out_name_too_long(c: Ctx) -> None:
    c.refused(["benchmark", "--episodes", "5", "--out", "new/" + "o" * 300, *FAST], "--out")


# -- bad input that was not one line ---------------------------------------------------------


def case_plan_with_an_sb3_agent(c: Ctx) -> None:
    assert main(["plan", "--model", str(PRETRAINED_DIR / "sb3-comfort")]) == 0  # now it works


def case_perf_with_an_sb3_agent(c: Ctx) -> None:
    c.refused(["perf", "--quick", "--model", "sb3-comfort"], "sb3-comfort")


def case_policy_that_is_a_class(c: Ctx) -> None:
    c.refused(["benchmark", "--policies", "planner.inference:GatedPlanner", "--out", "o"],
              "cannot be called without arguments")  # fmt: skip


def case_policy_that_is_a_function(c: Ctx) -> None:
    c.refused(["benchmark", "--policies", "json:dumps", "--out", "o"], "json:dumps")


def case_scenarios_seed_negative(c: Ctx) -> None:
    c.refused(["scenarios", "--traffic", "synthetic", "--seed", "-1", "--n", "3", "--out", "s.csv"],
              "--seed")  # fmt: skip


def case_datasets_n_too_large(c: Ctx) -> None:
    c.refused(["datasets", "--n", "10000000000", "--out", "ds"], "n must be an integer in")


def case_tau_step_too_fine(c: Ctx) -> None:
    data = c.driver_csv()
    c.refused(["personalize", "--data", str(data), "--out", "p", "--tau-step", "1e-12"],
              "thresholds")  # fmt: skip


def case_benchmark_episodes_too_many(c: Ctx) -> None:
    c.refused(["benchmark", "--episodes", "1000000000", "--out", "o"], "episodes must be")


def case_scenarios_n_too_many(c: Ctx) -> None:
    c.refused(["scenarios", "--traffic", "synthetic", "--n", "1000000000000", "--out", "s.csv"],
              "--n must be")  # fmt: skip


def case_personalize_data_dev_zero(c: Ctx) -> None:
    err = c.refused_rows(["personalize", "--data", "/dev/zero", "--out", "p"], "1 problem", 1)
    assert err[1] == "/dev/zero: not a regular file"


def case_personalize_data_fifo(c: Ctx) -> None:
    os.mkfifo(c.tmp / "f.csv")
    err = c.refused_rows(["personalize", "--data", "f.csv", "--out", "p"], "1 problem", 1)
    assert err[1] == "f.csv: not a regular file"


def case_perf_json_empty(c: Ctx) -> None:
    c.refused(["perf", "--quick", "--json", ""], "--json must be a file path")


def case_train_seed_negative(c: Ctx) -> None:
    c.refused(["train", "--seed", "-1", "--models", "benchmark-1", "--out", "m"],
              "--seed must be an integer >= 0")  # fmt: skip


def case_underscore_in_a_number(c: Ctx) -> None:
    data = c.driver_csv()
    lines = data.read_text().splitlines()
    col = lines[0].split(",").index("sx")
    cells = lines[1].split(",")
    cells[col] = "2_48"
    data.write_text("\n".join([lines[0], ",".join(cells), *lines[2:]]) + "\n")
    err = c.refused_rows(["personalize", "--data", str(data), "--out", "p"], "1 problem", 1)
    assert err[1].endswith("row 2, column sx: not a number, got '2_48'")


def case_seed_beyond_float64(c: Ctx) -> None:
    big = 9_007_199_254_740_993
    assert main(["scenarios", "--traffic", "synthetic", "--seed", str(big), "--n", "2",
                 "--out", "s.csv"]) == 0  # fmt: skip
    rows = (c.tmp / "s.csv").read_text().splitlines()
    col = rows[0].split(",").index("seed")
    assert [int(r.split(",")[col]) for r in rows[1:]] == [big, big + 1]


def case_seed_of_2_to_the_200(c: Ctx) -> None:
    c.refused(["scenarios", "--traffic", "synthetic", "--seed", str(2**200), "--n", "3",
               "--out", "s.csv"], "--seed must be")  # fmt: skip


def _highd(c: Ctx):
    from planner.personalization.synthetic import write_highd_recording
    from tests.test_highd import mirrored_pair, rewrite

    return write_highd_recording(c.tmp / "highd", mirrored_pair()), rewrite


def _highd_refused(c: Ctx, tracks, needle: str) -> None:
    c.refused_rows(["personalize", "--format", "highd", "--data", str(tracks), "--out", "p"],
                   needle, 1)  # fmt: skip


def case_highd_frame_rate_tiny(c: Ctx) -> None:
    from planner.personalization.highd import recording_files

    tracks, rewrite = _highd(c)
    ((_, _, recmeta),) = recording_files(tracks)
    rewrite(recmeta, lambda rows: rows[1].__setitem__(rows[0].index("frameRate"), "1e-300"))
    _highd_refused(c, tracks, "1 problem")


def case_highd_frame_rate_huge(c: Ctx) -> None:
    from planner.personalization.highd import recording_files

    tracks, rewrite = _highd(c)
    ((_, _, recmeta),) = recording_files(tracks)
    rewrite(recmeta, lambda rows: rows[1].__setitem__(rows[0].index("frameRate"), "1e300"))
    _highd_refused(c, tracks, "1 problem")


def case_highd_duplicate_track_ids(c: Ctx) -> None:
    from planner.personalization.highd import recording_files

    tracks, rewrite = _highd(c)
    ((_, meta, _),) = recording_files(tracks)

    def duplicate(rows):
        dup = list(rows[1])
        col = rows[0].index("drivingDirection")
        dup[col] = "1" if dup[col] == "2" else "2"
        rows.append(dup)

    rewrite(meta, duplicate)
    _highd_refused(c, tracks, "1 problem")


def case_one_non_utf8_byte(c: Ctx) -> None:
    from planner.personalization.recordings import read_records

    data = c.driver_csv()
    raw = data.read_bytes().split(b"\n")
    raw[3] = raw[3].replace(b".", b"\xff", 1)
    data.write_bytes(b"\n".join(raw))
    rec = read_records(data, skip_invalid=True)
    assert rec.n_rejected == 1 and len(rec) == 39


def case_a_million_bad_rows(c: Ctx) -> None:
    data = c.tmp / "bad.csv"
    with open(data, "w") as fh:
        fh.write("speed_mps,sx_min,sx_max,sx\n")
        fh.writelines("x,40,200,100\n" for _ in range(200_000))
    err = c.refused_rows(["personalize", "--data", str(data), "--out", "p"],
                         "200000 problems", 200_000)  # fmt: skip
    assert err[-1] == "... and 199950 more problems"


# -- memory ---------------------------------------------------------------------------------


def case_plan_batch_unchunked(c: Ctx) -> None:
    from planner.inference import planners

    p = planner.load_pretrained("planner-pcomf")
    X = np.column_stack([np.full(1000, 25.0), np.full(1000, 40.0), np.full(1000, 180.0)])
    whole = p.plan_batch(X)
    old = planners.CHUNK_ROWS
    planners.CHUNK_ROWS = 128  # a 10**7-row call goes through the same chunking
    try:
        assert np.array_equal(p.plan_batch(X), whole)
    finally:
        planners.CHUNK_ROWS = old


def case_study_holds_every_row(c: Ctx) -> None:
    from planner.evaluation.config import StudyArgs
    from planner.evaluation.study import run_study

    # Policies without float32 networks, so that only the merge could change a number: 5
    # shards of 7 episodes and one of 33 must give the same bytes.
    kw = dict(episodes=33, policies=("oracle-comfort", "always-longest"), progress=False,
              figures=False)  # fmt: skip
    run_study(StudyArgs(out="a", shard_episodes=7, **kw))
    run_study(StudyArgs(out="b", **kw))
    for name in ("summary.json", "episodes.csv"):
        assert (c.tmp / "a" / name).read_bytes() == (c.tmp / "b" / name).read_bytes()


CASES = {name.removeprefix("case_"): fn for name, fn in dict(globals()).items()
         if name.startswith("case_")}  # fmt: skip
SLOW = {"sigkill_leaves_partial_directory", "sigterm_leaves_partial_directory",
        "two_runs_into_one_out", "payload_through_personalize", "a_million_bad_rows"}  # fmt: skip


@pytest.mark.parametrize(
    "case",
    [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in CASES],
)
def test_every_case_of_the_issue(ctx, case):
    CASES[case](ctx)
