import warnings

import numpy as np
import pytest
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import PowerTransformer

from planner.datasets import make_dataset
from planner.inference import LogisticGate, RobustScaler, YeoJohnson, gate_features
from planner.training.gate import (
    MIN_GATE_RECORDS,
    GateConfig,
    fit_gate,
    fit_logistic_gate,
    tau_grid,
)
from planner.training.scaling import fit_yeo_johnson


def test_robust_scaler_is_eq13():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(500, 3)) * [3.0, 50.0, 20.0] + [20.0, 100.0, 150.0]
    sc = RobustScaler.fit(X)
    q5, q95 = np.percentile(X, [5, 95], axis=0)
    np.testing.assert_allclose(sc.transform(X), (X - np.median(X, axis=0)) / (q95 - q5))
    again = RobustScaler.from_dict(sc.to_dict())
    np.testing.assert_array_equal(again.transform(X), sc.transform(X))


def test_robust_scaler_refuses_constant_column():
    X = np.ones((10, 3))
    X[:, 0] = np.arange(10)
    with pytest.raises(ValueError, match="column 1"):
        RobustScaler.fit(X)


@pytest.mark.parametrize("case", ["gamma", "shifted", "comfort", "baseline"])
def test_yeo_johnson_matches_sklearn(case):
    rng = np.random.default_rng(1)
    if case in ("comfort", "baseline"):
        y = make_dataset(case, n=400, seed=1).y  # real S_x* targets
    else:  # skewed, with negative values too
        y = rng.gamma(2.0, 40.0, size=400) - (30.0 if case == "shifted" else 0.0)
    ours = fit_yeo_johnson(y)
    pt = PowerTransformer(method="yeo-johnson", standardize=True).fit(y[:, None])
    assert ours.lambda_ == pytest.approx(pt.lambdas_[0], abs=1e-12)
    np.testing.assert_allclose(ours.transform(y), pt.transform(y[:, None])[:, 0], atol=1e-6)
    z = np.linspace(-3, 3, 61)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # sklearn warns where it returns NaN
        theirs = pt.inverse_transform(z[:, None])[:, 0]
    ok = np.isfinite(theirs)
    assert ok.sum() > 40
    np.testing.assert_allclose(ours.inverse_transform(z)[ok], theirs[ok], atol=1e-6)
    assert np.isfinite(ours.inverse_transform(z)).all()  # where sklearn gives NaN, we do not
    np.testing.assert_allclose(ours.inverse_transform(ours.transform(y)), y, atol=1e-6)


def test_yeo_johnson_extrapolation_never_nan():
    yj = YeoJohnson(lambda_=-0.5, mean_=0.0, scale_=1.0)  # positive branch bounded by 2
    out = yj.inverse_transform(np.array([1.0, 1.99, 5.0, 50.0]))
    assert np.isfinite(out).all() and (np.diff(out) >= 0).all()


def test_tau_grid_is_the_papers():
    taus = tau_grid(GateConfig())
    assert len(taus) == 31 and taus[0] == 0.2 and taus[-1] == 0.8 and 0.7 in taus


@pytest.mark.parametrize(
    "kwargs, needle",
    [({"varpi": 0}, "varpi"), ({"delta": -1}, "delta"), ({"tau_step": 0}, "tau_step")],
)
def test_gate_config_refuses_bad_values(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        GateConfig(**kwargs)


def _domain(rng, n, fast):
    speed = rng.uniform(25, 33, n) if fast else rng.uniform(6, 14, n)
    lo = rng.uniform(5, 40, n)
    width = rng.uniform(150, 200, n) if fast else rng.uniform(10, 60, n)
    return np.column_stack([speed, lo, lo + width])


def test_old_labels_gate_prefers_p_where_p_data_lies():
    rng = np.random.default_rng(2)
    Xp, Xb = _domain(rng, 300, fast=True), _domain(rng, 600, fast=False)
    yp, yb = Xp[:, 2] - 1.0, Xb[:, 1] + 1.0
    noise = lambda n: rng.normal(0, 0.5, n)  # noqa: E731
    # The P head knows the P labels, the B head the B labels; each is poor on the other's.
    personal = (Xp, yp, yp + 30 + noise(300), yp + noise(300))
    baseline = (Xb, yb, yb + noise(600), yb + 30 + noise(600))
    # Labels from both validation sets (before 0.2); tests/test_heads_and_gates.py has the
    # paper's reading, labels from the personal rows only.
    fit = fit_gate(personal, baseline, GateConfig(label_rows="personal+baseline"))
    pp = fit.gate.probability(gate_features(Xp))
    pb = fit.gate.probability(gate_features(Xb))
    assert pp.mean() > 0.9 and pb.mean() < 0.1
    assert fit.r_P[np.flatnonzero(fit.taus == fit.tau)[0]] < 1.0
    assert fit.n_P_wins["personal"] > 290 and fit.n_P_wins["baseline"] < 10


def test_gate_numpy_equals_sklearn():
    rng = np.random.default_rng(3)
    u = np.column_stack([rng.uniform(5, 33, 400), rng.uniform(5, 245, 400)])
    z = (u[:, 0] / 33 + u[:, 1] / 245 + rng.normal(0, 0.3, 400)) > 1.0
    gate = fit_logistic_gate(u, z, GateConfig())
    lr = LogisticRegression(max_iter=1000).fit((u - u.mean(0)) / u.std(0), z.astype(int))
    np.testing.assert_allclose(
        gate.probability(u), lr.predict_proba((u - u.mean(0)) / u.std(0))[:, 1], atol=1e-6
    )
    again = LogisticGate.from_dict(gate.to_dict())
    np.testing.assert_array_equal(again.probability(u), gate.probability(u))


def test_degenerate_gate_is_constant_and_keeps_baseline():
    rng = np.random.default_rng(4)
    Xp, Xb = _domain(rng, 50, True), _domain(rng, 50, False)
    yp, yb = Xp[:, 2] - 1, Xb[:, 1] + 1
    # P never wins anywhere.
    fit = fit_gate((Xp, yp, yp, yp + 5), (Xb, yb, yb, yb + 5))
    assert fit.gate.degenerate and fit.gate.constant_ == 0.0
    assert (fit.gate.probability(gate_features(Xp)) == 0).all()


def test_gate_needs_minimum_records():
    X = np.array([[10.0, 5.0, 50.0]] * (MIN_GATE_RECORDS - 1))
    y = np.full(len(X), 20.0)
    with pytest.raises(ValueError, match="at least"):
        fit_gate((X, y, y, y), (X, y, y, y))
