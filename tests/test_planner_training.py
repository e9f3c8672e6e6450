import numpy as np
import pytest
import torch
from planner_helpers import BASELINE_SOURCE, TINY

from planner.catalog import load
from planner.datasets import Dataset
from planner.inference import YeoJohnson
from planner.training import (
    MIN_TRAIN_RECORDS,
    DataSpec,
    TrainConfig,
    personalize,
    train_models,
    train_single_head,
)
from planner.training.model import DualHeadMLP


def test_small_data_training_converges(tiny_stage1, tiny_gated, splits):
    s1 = tiny_stage1
    report = s1.metadata["stages"]["stage1"]
    assert report["best_val_loss"] < 0.05 * report["val_loss"][0]
    _, va, _ = splits("baseline")
    # Far better than predicting the mean (std of S_x* is tens of metres).
    assert s1.metadata["metrics"]["val"]["rmse"] < 0.1 * va.y.std()
    g = tiny_gated("comfort")
    m = g.metadata["metrics"]["personal_val"]
    assert m["P"]["rmse"] < m["B"]["rmse"]  # the P head learned the comfort labels


def test_stage2_keeps_backbone_and_b_head_bit_identical(tiny_stage1, tiny_gated):
    s1, g = tiny_stage1, tiny_gated("comfort")
    for k, v in s1.weights.items():
        assert g.weights[k].tobytes() == v.tobytes(), k
    assert any(k.startswith("head_p.") for k in g.weights)
    assert g.input_scaler.to_dict() == s1.input_scaler.to_dict()
    assert g.yj_b.to_dict() == s1.target.to_dict()


def test_numpy_path_equals_torch(tiny_gated, splits):
    g = tiny_gated("comfort")
    X = splits("comfort")[2].X
    net = DualHeadMLP.from_numpy(g.weights).double().eval()
    with torch.no_grad():
        yb, yp = net(torch.as_tensor(g.input_scaler.transform(X)))
    raw_b, raw_p = g.head_predictions(X)
    np.testing.assert_allclose(raw_b, g.yj_b.inverse_transform(yb.numpy()), atol=1e-6, rtol=0)
    np.testing.assert_allclose(raw_p, g.yj_p.inverse_transform(yp.numpy()), atol=1e-6, rtol=0)
    # float32 torch (as trained) agrees to float32 round-off in metres.
    with torch.no_grad():
        yb32 = (
            DualHeadMLP.from_numpy(g.weights)
            .eval()
            .forward_b(torch.as_tensor(g.input_scaler.transform(X), dtype=torch.float32))
        )
    np.testing.assert_allclose(raw_b, g.yj_b.inverse_transform(yb32.double().numpy()), atol=1e-3)


def test_hidden_p_head_option(tiny_stage1, splits):
    tr, va, _ = splits("mobility")
    _, bva, _ = splits("baseline")
    from planner.training import train_p_head

    cfg = TrainConfig(max_epochs=5, patience=5, p_hidden=8)
    g = train_p_head(tiny_stage1, tr, va, bva, config=cfg, progress=False)
    assert g.weights["head_p.0.weight"].shape == (8, 16)
    assert g.weights["head_p.2.weight"].shape == (1, 8)
    assert np.isfinite(g.plan_batch(va.X)).all()


def test_same_seed_same_weights_other_seed_differs(splits):
    tr, va, _ = splits("mobility")
    cfg = TrainConfig(max_epochs=3, patience=3)
    a = train_single_head(tr, va, config=cfg, seed=7, progress=False)
    b = train_single_head(tr, va, config=cfg, seed=7, progress=False)
    c = train_single_head(tr, va, config=cfg, seed=8, progress=False)
    for k in a.weights:
        assert np.array_equal(a.weights[k], b.weights[k])
    assert not all(np.array_equal(a.weights[k], c.weights[k]) for k in a.weights)


def test_training_leaves_torch_global_state_alone(splits):
    threads = torch.get_num_threads()
    state = torch.random.get_rng_state()
    tr, va, _ = splits("mobility")
    train_single_head(tr, va, config=TrainConfig(max_epochs=1), progress=False)
    assert torch.get_num_threads() == threads
    assert torch.equal(torch.random.get_rng_state(), state)


def _recorded(ds: Dataset, n: int, seed: int) -> Dataset:
    """Pretend recordings: observed S_x near the comfort optimum, no known a_lim."""
    rng = np.random.default_rng(seed)
    sub = ds.subset(np.arange(n))
    y = np.clip(sub.y + rng.normal(0, 2.0, n), sub.sx_min, sub.sx_max)
    return Dataset("recorded", float("nan"), sub.lane_width, sub.X, y, np.ones(n, bool))


def test_personalize_reuses_base_and_regenerates_baseline_val(tmp_path, tiny_gated, splits):
    base = tiny_gated("comfort")
    tr, va, _ = splits("comfort")
    train, val = _recorded(tr, 120, 0), _recorded(va, 30, 1)
    p = personalize(base, train, val, config=TrainConfig(max_epochs=10, patience=5), progress=False)
    for k, v in base.weights.items():
        if not k.startswith("head_p."):
            assert p.weights[k].tobytes() == v.tobytes(), k
    assert p.yj_b.to_dict() == base.yj_b.to_dict()
    assert p.input_scaler.to_dict() == base.input_scaler.to_dict()
    assert p.metadata["personalized_from"] == base.name
    assert p.metadata["data"]["train"]["rows"] == 120
    assert p.metadata["baseline_source"] == BASELINE_SOURCE
    assert p.metadata["data"]["baseline_val"]["rows"] == len(splits("baseline")[1])
    assert 0.2 <= p.tau <= 0.8
    # Recorded data has no a_lim (NaN): the artifact stores it as null and still round-trips.
    p.save(tmp_path / "personal")
    again = load(tmp_path / "personal")
    assert again.metadata["data"]["train"]["a_lim"] is None
    assert np.array_equal(again.plan_batch(va.X), p.plan_batch(va.X))
    # Same seed, same result.
    q = personalize(base, train, val, config=TrainConfig(max_epochs=10, patience=5), progress=False)
    assert np.array_equal(q.plan_batch(va.X), p.plan_batch(va.X))


def test_personalize_refuses_too_little_data(tiny_stage1, tiny_gated, splits):
    base = tiny_gated("comfort")
    tr, va, _ = splits("comfort")
    with pytest.raises(ValueError, match="train has"):
        personalize(base, tr.subset(np.arange(MIN_TRAIN_RECORDS - 1)), va, progress=False)
    with pytest.raises(ValueError, match="baseline_val"):
        personalize(tiny_stage1_without_source(tiny_stage1), tr, va, progress=False)


def tiny_stage1_without_source(tiny_stage1):
    s1 = tiny_stage1
    return type(s1)(s1.input_scaler, s1.target, dict(s1.weights), {"name": "no-source"})


def test_train_models_shares_stage1():
    data = DataSpec(n_baseline=600, n_comfort=200, n_mobility=200, data_seed=1)
    cfg = TrainConfig(max_epochs=3, patience=3)
    models = train_models(["planner-pmobi", "benchmark-1"], config=cfg, data=data, progress=False)
    assert list(models) == ["planner-pmobi", "benchmark-1"]
    g, b1 = models["planner-pmobi"], models["benchmark-1"]
    for k, v in b1.weights.items():
        assert np.array_equal(g.weights[k], v)
    assert set(g.metadata["metrics"]) == {
        "personal_val",
        "personal_test",
        "baseline_val",
        "baseline_test",
    }
    with pytest.raises(ValueError, match="models must be among"):
        train_models(["planner-x"], config=cfg, data=data, progress=False)


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"batch_size": 0}, "batch_size"),
        ({"dropout": 1.0}, "dropout"),
        ({"hidden": ()}, "hidden"),
        ({"lr_head": float("nan")}, "lr_head"),
        ({"p_hidden": -1}, "p_hidden"),
    ],
)
def test_train_config_refuses_bad_values(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        TrainConfig(**kwargs)


def test_config_round_trips(tiny_stage1):
    assert TrainConfig.from_dict(TINY.to_dict()) == TINY
    assert isinstance(YeoJohnson.from_dict(tiny_stage1.target.to_dict()), YeoJohnson)
