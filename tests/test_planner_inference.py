import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import planner
from lc_env.actions import action_to_sx
from planner.catalog import load, load_pretrained, register_pretrained, unregister_pretrained
from planner.io import write_manifest


def _random_inputs(n, seed=0):
    rng = np.random.default_rng(seed)
    lo = rng.uniform(5, 245, n)
    hi = lo + rng.uniform(0.1, 250 - lo)
    # Include speeds far outside the training range: the clamp must still hold.
    return np.column_stack([rng.uniform(1, 80, n), lo, hi])


@pytest.mark.parametrize("which", ["gated", "single"])
def test_output_always_inside_range(which, tiny_stage1, tiny_gated):
    p = tiny_gated("comfort") if which == "gated" else tiny_stage1
    X = _random_inputs(3000)
    d = p.plan_details(X)
    assert ((d.sx >= X[:, 1]) & (d.sx <= X[:, 2])).all()
    assert np.array_equal(d.clamped, (d.sx_raw < X[:, 1]) | (d.sx_raw > X[:, 2]))
    assert np.array_equal(d.sx, np.clip(d.sx_raw, X[:, 1], X[:, 2]))
    # plan_batch takes the Yeo–Johnson inverse in log form, plan_details the power form.
    np.testing.assert_allclose(p.plan_batch(X), d.sx, rtol=0, atol=1e-9)
    # plan() takes the float64 scalar path, plan_batch float32 blocks: equal to well under 1 mm.
    assert p.plan(*X[0]) == pytest.approx(d.sx[0], abs=1e-3)


def test_gated_details_are_consistent(tiny_gated, splits):
    g = tiny_gated("comfort")
    X = splits("comfort")[1].X
    d = g.plan_details(X)
    prob = g.gate_probability(X)
    np.testing.assert_allclose(d.gate_probability, prob, rtol=1e-12)  # folded coefficients
    np.testing.assert_array_equal(d.head == "P", prob > g.tau)
    np.testing.assert_array_equal(g.head_used(X), d.head)
    raw_b, raw_p = g.head_predictions(X)
    # plan_details takes the plan-time path, head_predictions the float64 reference.
    np.testing.assert_allclose(d.sx_raw, np.where(d.head == "P", raw_p, raw_b), rtol=0, atol=1e-3)
    # The gate sends comfort-like inputs to P more often than baseline-like ones.
    assert prob.mean() > g.gate_probability(splits("baseline")[1].X).mean()


@pytest.mark.parametrize(
    "row, needle",
    [
        ([np.nan, 10.0, 50.0], "speed must be finite"),
        ([10.0, np.inf, 50.0], "sx_min must be finite"),
        ([10.0, 10.0, -np.inf], "sx_max must be finite"),
        ([0.0, 10.0, 50.0], r"speed must be in \[1, 100\] m/s, got 0.0"),
        ([-5.0, 10.0, 50.0], r"speed must be in \[1, 100\] m/s, got -5.0"),
        ([10.0, 60.0, 50.0], "sx_min must be < sx_max"),
        ([10.0, 50.0, 50.0], "sx_min must be < sx_max"),
        ([10.0, 0.0, 50.0], r"sx_min must be in \[1, 10000\] m, got 0.0"),
        ([1e3, 10.0, 50.0], r"speed must be in \[1, 100\] m/s, got 1000.0"),
        ([10.0, 10.0, 1e5], r"sx_max must be in \[1, 10000\] m, got 100000.0"),
    ],
)
def test_bad_input_is_refused(row, needle, tiny_gated):
    g = tiny_gated("comfort")
    with pytest.raises(ValueError, match=needle):
        g.plan(*row)
    X = np.array([[20.0, 10.0, 100.0], row])
    for call in (g.plan_batch, g.plan_details, g.gate_probability, g.head_used, g.predict):
        with pytest.raises(ValueError, match=needle):
            call(X)


def test_bad_shapes_are_refused(tiny_gated):
    g = tiny_gated("comfort")
    for bad in (np.zeros((4, 2)), np.zeros((2, 2, 3)), "fast"):
        with pytest.raises(ValueError, match="X must"):
            g.plan_batch(bad)


def test_predict_single_and_batched(tiny_gated, splits):
    g = tiny_gated("comfort")
    X = splits("comfort")[2].X[:7].astype(np.float32)
    act, state = g.predict(X, state="s", episode_start=np.ones(7, bool))
    assert act.shape == (7, 1) and act.dtype == np.float32 and state == "s"
    assert ((act >= -1) & (act <= 1)).all()
    sx = g.plan_batch(X.astype(np.float64))
    np.testing.assert_allclose(action_to_sx(act[:, 0], X[:, 1], X[:, 2]), sx, rtol=1e-5)
    one, none = g.predict(X[0])
    assert one.shape == (1,) and none is None and one[0] == act[0, 0]


class _ToyLaneChangeEnv(gym.Env):
    """LaneChange-v0's spaces and one-step episodes; reward = -|S_x - S_x*| (baseline)."""

    observation_space = gym.spaces.Box(0.0, 300.0, shape=(3,), dtype=np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        lo = self.np_random.uniform(5, 200)
        self._obs = np.array(
            [self.np_random.uniform(6, 33), lo, lo + self.np_random.uniform(5, 250 - lo)],
            dtype=np.float32,
        )
        return self._obs, {}

    def step(self, action):
        from planner.oracle import optimal_sx

        v, lo, hi = self._obs.astype(float)
        sx = float(action_to_sx(action[0], lo, hi))
        return self._obs, -abs(sx - float(optimal_sx(v, lo, hi, 0.12 * 9.81))), True, False, {}


def test_evaluate_policy_accepts_planner(tiny_stage1):
    from stable_baselines3.common.evaluation import evaluate_policy

    env = _ToyLaneChangeEnv()
    env.reset(seed=0)
    mean, std = evaluate_policy(tiny_stage1, env, n_eval_episodes=20, warn=False)
    assert np.isfinite(mean) and mean > -40  # far better than random actions (about -80)


def test_save_load_round_trips_exactly(tmp_path, tiny_stage1, tiny_gated):
    for p in (tiny_gated("comfort"), tiny_stage1):
        path = tmp_path / p.name
        p.save(path)
        q = planner.load(path)
        assert type(q) is type(p)
        assert set(q.weights) == set(p.weights)
        for k in p.weights:
            assert q.weights[k].dtype == np.float32
            assert q.weights[k].tobytes() == p.weights[k].tobytes()
        X = _random_inputs(500, seed=1)
        a, b = p.plan_details(X), q.plan_details(X)
        assert np.array_equal(a.sx, b.sx) and np.array_equal(a.head, b.head)
        assert json.dumps(q.metadata, sort_keys=True) == json.dumps(
            json.loads(json.dumps(q.metadata)), sort_keys=True
        )
        assert q.metadata["name"] == p.name
        if hasattr(p, "tau"):
            assert q.tau == p.tau and q.gate.to_dict() == p.gate.to_dict()
        # Saving over an existing artifact replaces it.
        q.save(path)
        assert planner.load(path).name == p.name


def _corrupt(path, how, tiny_stage1):
    w, m = path / "weights.safetensors", path / "planner.json"
    if how == "truncated":
        w.write_bytes(w.read_bytes()[:-100])
    elif how == "flipped":
        data = bytearray(w.read_bytes())
        data[-5] ^= 0xFF
        w.write_bytes(bytes(data))
    elif how == "missing-weights":
        w.unlink()
    elif how == "bad-json":
        m.write_text(m.read_text()[:50])
    elif how == "version":
        meta = json.loads(m.read_text())
        meta["format_version"] = 99
        m.write_text(json.dumps(meta))
    elif how == "tensor-list":
        meta = json.loads(m.read_text())
        meta["weights"]["tensors"]["head_b.weight"] = [1, 3]
        m.write_text(json.dumps(meta))
    elif how == "other-weights":
        other = path.parent / "other"
        tiny_stage1.save(other)
        w.write_bytes((other / "weights.safetensors").read_bytes())
    elif how == "no-gate":
        meta = json.loads(m.read_text())
        del meta["gate"]
        m.write_text(json.dumps(meta))
    elif how == "outside-file":
        meta = json.loads(m.read_text())
        meta["weights"]["file"] = "../../etc/passwd"
        m.write_text(json.dumps(meta))
    elif how == "tensors-not-a-map":
        meta = json.loads(m.read_text())
        meta["weights"]["tensors"] = "abc"
        m.write_text(json.dumps(meta))
    if how not in ("truncated", "flipped", "missing-weights"):
        # Rewrite the manifest, as someone who means the edit would, so that the checks behind
        # it are what refuses the artifact (an edit alone is caught by the manifest).
        write_manifest(path, ("planner.json", "weights.safetensors"))


@pytest.mark.parametrize(
    "how, needle",
    [
        ("truncated", "but the artifact lists"),
        ("flipped", "checksum mismatch"),
        ("missing-weights", "is missing"),
        ("bad-json", "corrupted or truncated JSON"),
        ("version", "format version 99"),
        ("tensor-list", "do not match"),
        ("other-weights", "checksum mismatch"),
        ("no-gate", "malformed artifact"),
        ("outside-file", "bare file name"),
        ("tensors-not-a-map", "malformed artifact"),
    ],
)
def test_damaged_artifact_is_refused(tmp_path, how, needle, tiny_gated, tiny_stage1):
    path = tmp_path / "m"
    tiny_gated("comfort").save(path)
    _corrupt(path, how, tiny_stage1)
    with pytest.raises(ValueError, match=needle):
        load(path)


def test_load_refuses_non_artifacts(tmp_path):
    with pytest.raises(ValueError, match="no planner artifact"):
        load(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="planner.json is missing"):
        load(tmp_path / "empty")


def test_load_pretrained_names_and_extension_point(tmp_path, tiny_stage1):
    with pytest.raises(ValueError, match="available: .*planner-pcomf.*benchmark-3"):
        load_pretrained("no-such-model")
    path = tmp_path / "mine"
    tiny_stage1.save(path)
    register_pretrained("test-tiny", lambda name: load(path))
    try:
        assert load_pretrained("test-tiny").name == "tiny-b1"
        assert "test-tiny" in planner.available_pretrained()
        with pytest.raises(ValueError, match="registered already"):
            register_pretrained("test-tiny", "planner.catalog:load_pretrained")
    finally:
        unregister_pretrained("test-tiny")


def test_planning_from_an_artifact_imports_no_torch_or_sklearn(tmp_path, tiny_gated):
    path = tmp_path / "m"
    tiny_gated("comfort").save(path)
    code = (
        "import sys, numpy as np, planner;"
        f"p = planner.load({str(path)!r});"
        "p.plan(27.0, 67.66, 239.04); p.predict(np.array([27.0, 67.66, 239.04], np.float32));"
        "p.gate_probability(np.array([[27.0, 67.66, 239.04]]));"
        "bad = [m for m in ('torch', 'sklearn', 'highway_env') if m in sys.modules];"
        "print(bad); sys.exit(1 if bad else 0)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_shipped_models_load_and_plan_without_torch():
    code = (
        "import sys, numpy as np, planner;"
        "names = ['planner-pcomf', 'planner-pmobi', 'benchmark-1', 'benchmark-2', 'benchmark-3'];"
        "ps = [planner.load_pretrained(n) for n in names];"
        "X = np.array([[27.056, 67.66, 239.04], [10.0, 5.0, 250.0]]);"
        "out = [p.plan_batch(X) for p in ps];"
        "assert all(((o >= X[:, 1]) & (o <= X[:, 2])).all() for o in out);"
        "assert [p.kind for p in ps] == ['gated'] * 2 + ['single'] * 3;"
        "assert all(0.2 <= p.tau <= 0.8 for p in ps[:2]);"
        "assert all('reproduce' in p.metadata for p in ps);"
        "bad = [m for m in ('torch', 'sklearn', 'highway_env') if m in sys.modules];"
        "print(bad); sys.exit(1 if bad else 0)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_shipped_planners_share_benchmark1_backbone():
    b1 = load_pretrained("benchmark-1")
    for name in ("planner-pcomf", "planner-pmobi"):
        g = load_pretrained(name)
        for k, v in b1.weights.items():
            assert g.weights[k].tobytes() == v.tobytes()
