"""P heads (linear, residual, physics) and gates (the paper's labels read literally, the old
labels, error weighting, density ratio), and the artifact format that records them."""

import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from planner_helpers import TINY

from lc_env.constants import G
from planner.catalog import load
from planner.inference import GatedPlanner, LogisticGate, gate_features
from planner.inference.heads import SpeedLaw
from planner.oracle import optimal_sx
from planner.personalization.synthetic import DriverRule, synthetic_driver, synthetic_scenarios
from planner.training import TrainConfig, train_p_head
from planner.training.gate import (
    SUPPORT_PROBABILITY,
    GateConfig,
    fit_density_gate,
    fit_gate,
    fit_logistic_gate,
)
from planner.training.model import DualHeadMLP
from planner.training.physics import censoring, fit_speed_law

V1_ARTIFACT = Path(__file__).parent / "data" / "planner-pcomf-v1"


def _domain(rng, n, fast):
    speed = rng.uniform(25, 33, n) if fast else rng.uniform(6, 14, n)
    lo = rng.uniform(5, 40, n)
    width = rng.uniform(150, 200, n) if fast else rng.uniform(10, 60, n)
    return np.column_stack([speed, lo, lo + width])


def _two_domains(seed=5):
    """Personal rows where P wins on fast rows and B on the slowest ones; baseline rows where
    B always wins."""
    rng = np.random.default_rng(seed)
    Xp = np.vstack([_domain(rng, 150, True), _domain(rng, 60, False)])
    Xb = _domain(rng, 400, False)
    yp, yb = Xp[:, 2] - 1.0, Xb[:, 1] + 1.0
    slow = Xp[:, 0] < 20
    pred_b_p = yp + np.where(slow, 0.1, 25.0)
    pred_p_p = yp + np.where(slow, 3.0, 0.2)
    personal = (Xp, yp, pred_b_p, pred_p_p)
    baseline = (Xb, yb, yb + 0.1, yb + 30.0)
    return personal, baseline


# -- the gate's labels -------------------------------------------------------------------


def test_literal_labels_come_from_the_personal_validation_rows_only():
    personal, baseline = _two_domains()
    fit = fit_gate(personal, baseline)  # default: the paper read literally
    Xp, yp, pb, pp = personal
    z = (pp - yp) ** 2 < (pb - yp) ** 2
    expected = fit_logistic_gate(gate_features(Xp), z, GateConfig())
    np.testing.assert_array_equal(fit.gate.coef_, expected.coef_)
    assert fit.gate.intercept_ == expected.intercept_
    # The baseline rows' predictions change r_B only, never the gate.
    Xb, yb, bb, bp = baseline
    other = fit_gate(personal, (Xb, yb, bb, yb - 5.0))
    np.testing.assert_array_equal(other.gate.coef_, fit.gate.coef_)
    assert fit.gate.probability_of(Xp[:150]).mean() > 0.9  # fast personal rows: P


def test_old_option_reproduces_the_labels_of_both_validation_sets():
    personal, baseline = _two_domains()
    fit = fit_gate(personal, baseline, GateConfig(label_rows="personal+baseline"))
    (Xp, yp, pbp, ppp), (Xb, yb, pbb, ppb) = personal, baseline
    u = np.vstack([gate_features(Xp), gate_features(Xb)])
    z = np.concatenate([(ppp - yp) ** 2 < (pbp - yp) ** 2, (ppb - yb) ** 2 < (pbb - yb) ** 2])
    expected = fit_logistic_gate(u, z, GateConfig())
    np.testing.assert_array_equal(fit.gate.coef_, expected.coef_)
    assert fit.n_P_wins == {"personal": 150, "baseline": 0}
    # Outvoted by the baseline rows, the old gate trusts P less on the personal rows.
    literal = fit_gate(personal, baseline)
    assert fit.gate.probability_of(Xp).mean() < literal.gate.probability_of(Xp).mean()


def test_error_weighting_ignores_ties_and_weighs_regret():
    rng = np.random.default_rng(6)
    Xp = _domain(rng, 200, True)
    y = Xp[:, 2] - 1.0
    tie = np.arange(200) < 120  # both heads on the same bound: e_P == e_B
    pb = np.where(tie, y, y + 20.0)
    pp = np.where(tie, y, y + 0.1)
    personal = (Xp, y, pb, pp)
    baseline = (Xp, y, y, y + 1.0)
    weighted = fit_gate(personal, baseline, GateConfig(weighting="error"))
    # Only the rows where P is 20 m better count: P always wins there.
    assert weighted.gate.degenerate and weighted.gate.constant_ == 1.0
    unweighted = fit_gate(personal, baseline)
    assert not unweighted.gate.degenerate  # ties count as B wins (eq. 22 is strict)


def test_gate_config_refuses_unknown_choices():
    for kw, needle in (
        ({"label_rows": "baseline"}, "label_rows"),
        ({"weighting": "squared"}, "weighting"),
        ({"method": "oracle"}, "method"),
    ):
        with pytest.raises(ValueError, match=needle):
            GateConfig(**kw)


@pytest.mark.parametrize(
    "kw, needle",
    [
        (
            {"label_rows": "personal+baseline"},
            "label_rows='personal\\+baseline' applies to the error-winner",
        ),
        ({"weighting": "error"}, "weighting='error' applies to the error-winner gate only"),
        ({"class_weight": "balanced"}, "class_weight='balanced' applies"),
        ({"tau_min": 0.5}, "support threshold 0.2, outside tau_min=0.5"),
    ],
)
def test_density_gate_config_refuses_settings_it_would_ignore(kw, needle):
    with pytest.raises(ValueError, match=needle):
        GateConfig(method="density-ratio", **kw)


def test_gate_config_reads_a_0_1_record_as_it_was_fitted():
    old = {k: v for k, v in GateConfig().to_dict().items() if k not in ("label_rows",)}
    assert GateConfig.from_dict(old).label_rows == "personal+baseline"
    new = GateConfig(weighting="error").to_dict()
    assert GateConfig.from_dict(new) == GateConfig(weighting="error")


# -- the density-ratio gate --------------------------------------------------------------


def test_density_gate_sends_out_of_support_inputs_to_the_b_head():
    fast = synthetic_scenarios(300, (80, 120), seed=1)
    everywhere = synthetic_scenarios(2000, (20, 120), seed=2)
    gate = fit_density_gate(fast, everywhere, GateConfig())
    assert gate.features == "quadratic" and gate.method == "density-ratio"
    slow = synthetic_scenarios(500, (20, 50), seed=3)
    assert (gate.probability_of(slow) < SUPPORT_PROBABILITY).all()
    inside = synthetic_scenarios(500, (90, 110), seed=4)
    assert (gate.probability_of(inside) > 0.5).mean() > 0.95
    y_fast, y_all = fast[:, 2], everywhere[:, 1]
    fit = fit_gate(
        (fast, y_fast, y_fast - 3, y_fast),
        (everywhere, y_all, y_all, y_all + 9),
        GateConfig(method="density-ratio"),
    )
    assert fit.tau == SUPPORT_PROBABILITY  # the support threshold, not searched
    with pytest.raises(ValueError, match=r"personal_X must have shape \(N, 3\)"):
        fit_density_gate(fast[:, :2], everywhere, GateConfig())


def test_quadratic_gate_round_trips_and_checks_shapes():
    gate = LogisticGate(np.zeros(9), np.ones(9), np.arange(9.0), 0.5, features="quadratic")
    again = LogisticGate.from_dict(json.loads(json.dumps(gate.to_dict())))
    X = synthetic_scenarios(50, (20, 120), seed=0)
    np.testing.assert_array_equal(again.probability_of(X), gate.probability_of(X))
    with pytest.raises(ValueError, match=r"shape \(9,\)"):
        LogisticGate(np.zeros(2), np.ones(2), np.zeros(2), 0.0, features="quadratic")
    # A format-1 gate (no features or method recorded) is the paper's.
    old = {"mean": [0, 0], "scale": [1, 1], "coef": [1, 1], "intercept": 0.0, "constant": None}
    assert LogisticGate.from_dict(old).features == "speed_width"
    for bad, needle in (
        (np.array([25.0, 50.0, 200.0]), r"X must have shape \(N, 3\)"),
        ([[np.nan, 50.0, 200.0]], "X must be finite"),
        ([[1e200, 50.0, 200.0]], "too large for quadratic gate features"),
    ):
        with pytest.raises(ValueError, match=needle):
            gate.probability_of(bad)


# -- the residual P head -----------------------------------------------------------------


@pytest.fixture(scope="module")
def tiny_plus(tiny_stage1, splits):
    tr, va, te = splits("comfort")
    _, bva, _ = splits("baseline")
    config = replace(TINY, p_head="residual", residual_hidden=(16, 8))
    return train_p_head(
        tiny_stage1, tr, va, bva, config=config, gate_config=GateConfig(weighting="error"),
        seed=0, progress=False, name="tiny-plus", test=te,
    )  # fmt: skip


def test_residual_head_keeps_the_backbone_and_b_head_bit_identical(tiny_stage1, tiny_plus):
    assert tiny_plus.p_head == "residual"
    for k, v in tiny_stage1.weights.items():
        assert tiny_plus.weights[k].tobytes() == v.tobytes(), k
    assert tiny_plus.weights["head_p.0.weight"].shape == (16, 16 + 3)
    X = synthetic_scenarios(400, (20, 120), seed=9)
    raw_b, _ = tiny_plus.head_predictions(X)
    np.testing.assert_array_equal(raw_b, tiny_stage1.predict_raw(X))


def test_residual_head_output_inside_the_range_and_equal_to_torch(tiny_stage1, tiny_plus):
    X = synthetic_scenarios(400, (20, 120), seed=10)
    sx = tiny_plus.plan_batch(X)
    assert ((sx >= X[:, 1]) & (sx <= X[:, 2])).all()
    # The numpy forward pass equals the torch network it was trained as (float64).
    head = torch.nn.Sequential(
        torch.nn.Linear(19, 16), torch.nn.ReLU(), torch.nn.Linear(16, 8), torch.nn.ReLU(),
        torch.nn.Linear(8, 1),
    ).double()  # fmt: skip
    head.load_state_dict(
        {k.removeprefix("head_p."): torch.tensor(np.array(v)).double() for k, v in
         tiny_plus.weights.items() if k.startswith("head_p.")}
    )  # fmt: skip
    net = DualHeadMLP.from_numpy(tiny_stage1.weights).double().eval()
    xt = torch.as_tensor(tiny_plus.input_scaler.transform(X))
    with torch.no_grad():
        h = net.features(xt)
        base = np.clip(tiny_stage1.predict_raw(X), X[:, 1], X[:, 2])
        y = tiny_plus.yj_p.transform(base) + head(torch.cat([h, xt], 1))[:, 0].numpy()
    np.testing.assert_allclose(tiny_plus.head_predictions(X)[1], tiny_plus.yj_p.inverse_transform(y),
                               atol=1e-6)  # fmt: skip


def test_residual_head_learns_the_comfort_profile_better_than_linear(tiny_plus, tiny_gated):
    plus = tiny_plus.metadata["metrics"]["personal_val"]["P"]["rmse"]
    linear = tiny_gated("comfort").metadata["metrics"]["personal_val"]["P"]["rmse"]
    assert plus < 0.7 * linear  # tiny data and 40 epochs; at full scale 0.11 m against 18.7 m


def test_v2_artifact_round_trip_records_the_head(tiny_plus, tmp_path):
    tiny_plus.save(tmp_path / "p")
    meta = json.loads((tmp_path / "p" / "planner.json").read_text())
    assert meta["format_version"] == 3 and meta["p_head"]["kind"] == "residual"
    again = load(tmp_path / "p")
    X = synthetic_scenarios(100, (20, 120), seed=11)
    np.testing.assert_array_equal(again.plan_batch(X), tiny_plus.plan_batch(X))


def test_format_1_artifacts_still_load_and_plan_as_before(tmp_path):
    meta = json.loads((V1_ARTIFACT / "planner.json").read_text())
    assert meta["format_version"] == 1 and "p_head" not in meta
    p = load(V1_ARTIFACT)
    assert p.p_head == "linear" and p.gate.features == "speed_width"
    X = np.array([[27.0556, 67.66, 239.04], [10.0, 5.0, 250.0], [30.0, 100.0, 120.0],
                  [20.0, 20.0, 200.0]])  # fmt: skip
    d = p.plan_details(X)
    # What the code that wrote this artifact (format 1) planned.
    np.testing.assert_allclose(d.sx, [114.36941432, 42.08596608, 120.0, 84.44080142], atol=1e-6)
    assert list(d.head) == ["B", "B", "P", "B"]
    shutil.copytree(V1_ARTIFACT, tmp_path / "v")
    meta["format_version"] = 4
    (tmp_path / "v" / "planner.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="format version 4 is not supported.*1 or 2 or 3"):
        load(tmp_path / "v")


# -- the physics P head ------------------------------------------------------------------


@pytest.mark.parametrize("exponent", [0.0, -0.6])
def test_physics_head_recovers_a_known_limit_from_noiseless_records(exponent):
    rule = DriverRule(0.05 * G, exponent=exponent)
    rec = synthetic_driver(60, rule=rule, noise_std=0.0, seed=4)
    law, fit = fit_speed_law(rec.X, rec.y, degree=1)
    speeds = np.array([85.0, 100.0, 115.0]) / 3.6
    np.testing.assert_allclose(law.accel_limit(speeds), rule.limit(speeds), rtol=1e-6)
    with pytest.raises(ValueError, match=r"speed must be in \[1, 100\] m/s, got -5.0"):
        law.sx([-5.0])
    assert fit.rmse < 1e-6 and fit.upper > 0  # records on S_x,max were part of the fit


def test_physics_fit_is_censoring_aware():
    # Every record sits on S_x,max of a range shorter than the driver's wish: the clamped law
    # explains them all, however long the unclamped law is (but not shorter than the ranges).
    X = np.column_stack([np.full(20, 25.0), np.full(20, 20.0), np.linspace(60, 120, 20)])
    y = X[:, 2].copy()
    upper, lower = censoring(X, y)
    assert upper.all() and not lower.any()
    law, fit = fit_speed_law(X, y, degree=0)
    assert (law.sx(X[:, 0]) >= X[:, 2] - 1e-6).all() and fit.rmse < 1e-6


@pytest.mark.parametrize(
    "X, y, needle",
    [
        (
            [[25.0, 20.0, 90.0], [-1.0, 20.0, 90.0]],
            [50.0, 50.0],
            r"speed must be in \[1, 100\] m/s, got -1.0",
        ),
        ([[25.0, 90.0, 20.0], [25.0, 20.0, 90.0]], [50.0, 50.0], "sx_min must be < sx_max"),
        ([[25.0, 20.0, 90.0], [25.0, 20.0, 90.0]], [50.0, 0.0], "y must be > 0, got 0.0 at row 1"),
        ([[25.0, 20.0, 90.0]], [50.0, 60.0], r"need X \(N, 3\) and y \(N,\)"),
        ([[25.0, 20.0, 90.0]], [float("nan")], "y must be finite"),
    ],
)
def test_physics_fit_refuses_bad_records(X, y, needle):
    with pytest.raises(ValueError, match=needle):
        fit_speed_law(X, y, degree=0)


def test_physics_head_in_a_gated_planner(tiny_stage1, splits, tmp_path):
    rec = synthetic_driver(120, noise_std=0.0, seed=2)
    ds = rec.to_dataset()
    tr, va, _ = ds.split(0)
    _, bva, _ = splits("baseline")
    planner = train_p_head(
        tiny_stage1, tr, va, bva, config=TrainConfig(p_head="physics"),
        gate_config=GateConfig(method="density-ratio"), progress=False,
    )  # fmt: skip
    assert planner.p_head == "physics" and planner.yj_p is None
    assert not any(k.startswith("head_p.") for k in planner.weights)
    planner.save(tmp_path / "phys")
    again = load(tmp_path / "phys")
    assert isinstance(again.law, SpeedLaw)
    X = synthetic_scenarios(300, (90, 110), seed=12)
    rule = optimal_sx(X[:, 0], X[:, 1], X[:, 2], 0.06 * G)
    np.testing.assert_allclose(again.plan_batch(X), rule, atol=1e-6)
    slow = synthetic_scenarios(300, (20, 40), seed=13)
    # The B head alone (round-off apart: a single-head planner takes its inverse in log form).
    np.testing.assert_allclose(
        again.plan_batch(slow), tiny_stage1.plan_batch(slow), rtol=0, atol=1e-9
    )


def test_gated_planner_refuses_an_inconsistent_head(tiny_plus):
    w = dict(tiny_plus.weights)
    args = (tiny_plus.input_scaler, tiny_plus.yj_b, tiny_plus.yj_p, w, tiny_plus.gate, 0.5, {})
    with pytest.raises(ValueError, match="physics P head needs law"):
        GatedPlanner(*args, "physics")
    with pytest.raises(ValueError, match="does not fit"):
        GatedPlanner(*args, "linear")  # residual tensors are 3 inputs wider
    with pytest.raises(ValueError, match="p_head"):
        GatedPlanner(*args, "deep")


def test_gated_planner_refuses_a_head_kind_its_layers_contradict(tiny_gated):
    linear = tiny_gated()
    args = (
        linear.input_scaler,
        linear.yj_b,
        linear.yj_p,
        dict(linear.weights),
        linear.gate,
        0.5,
        {},
    )
    assert GatedPlanner(*args, "linear").p_head == "linear"
    with pytest.raises(ValueError, match="a hidden P head cannot have 1 layers"):
        GatedPlanner(*args, "hidden")


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"p_head": "hidden", "p_hidden": 0}, "p_hidden must be >= 1"),
        ({"p_head": "residual", "p_hidden": 8}, "p_hidden applies to p_head='hidden' only"),
        ({"residual_hidden": ()}, "residual_hidden"),
        ({"physics_degree": -1}, "physics_degree"),
        ({"p_head": "cubic"}, "p_head"),
    ],
)
def test_train_config_refuses_bad_heads(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        TrainConfig(**kwargs)


def test_train_config_keeps_the_old_p_hidden_meaning():
    assert TrainConfig().p_head == "linear"
    assert TrainConfig(p_hidden=8).p_head == "hidden"
    assert TrainConfig(p_head="hidden").p_hidden == 16
    old = TrainConfig().to_dict()
    for key in ("p_head", "residual_hidden", "physics_degree"):
        old.pop(key)
    assert TrainConfig.from_dict(old) == TrainConfig()
