"""The planners' prepared plan-time path against the float64 reference path.

That a row's plan does not depend on the rest of its batch is checked in tests/test_plan_rows.py."""

import warnings

import numpy as np
import pytest

import planner
from planner.catalog import SHIPPED_DRIVEN, SHIPPED_PLANNERS
from planner.datasets import off_grid_scenarios
from planner.inference import compiled
from planner.oracle import exhaustive_search

TOL_M = 1e-3  # a planner variant against the reference path (module notes of compiled)
TOL_SHIPPED_M = 1e-6  # the shipped planners (float64 throughout: ~1e-12 m here)


def _reference(p, X):
    """plan_details' S_x and head as the float64 reference path computes them."""
    if hasattr(p, "gate"):
        raw_b, raw_p = p.head_predictions(X)
        use_p = p.gate.probability_of(X) > p.tau
        raw = np.where(use_p, raw_p, raw_b)
        head = np.where(use_p, "P", "B")
    else:
        raw = p.predict_raw(X)
        head = np.full(len(X), "single")
    return np.clip(raw, X[:, 1], X[:, 2]), head


@pytest.fixture(scope="module")
def inputs():
    return off_grid_scenarios(20_000, 0)


@pytest.mark.parametrize("name", SHIPPED_PLANNERS + SHIPPED_DRIVEN)
def test_batches_equal_the_reference_path_to_round_off(name, inputs):
    p = planner.load_pretrained(name)
    ref, head = _reference(p, inputs)
    d = p.plan_details(inputs)
    assert np.abs(d.sx - ref).max() <= TOL_SHIPPED_M
    assert np.array_equal(d.head, head)  # the gate chooses the same head everywhere
    # plan_batch takes the Yeo–Johnson inverse in log form (scaling.log1p_inverse): round-off.
    assert np.abs(p.plan_batch(inputs) - d.sx).max() <= 1e-9
    # One scenario at a time (the scalar path) agrees too, and chooses the same head.
    rows = inputs[:: len(inputs) // 300]
    single = np.array([p.plan(*map(float, r)) for r in rows])
    assert np.abs(single - p.plan_batch(rows)).max() <= 1e-9


def test_kept_block_buffers_follow_a_changed_block_size(monkeypatch):
    p = planner.load_pretrained("planner-pcomf")
    X = off_grid_scenarios(2_000, 5)
    want = p.plan_batch(X)
    for rows in (100, 512, compiled.BLOCK_ROWS):
        monkeypatch.setattr(compiled, "BLOCK_ROWS", rows)
        assert np.array_equal(p.plan_batch(X), want)
        assert np.array_equal(p.plan_batch(X), p.plan_batch(X))  # reused buffers: same rows


def test_predict_and_plan_accept_numpy_scalars_and_refuse_bad_ones():
    p = planner.load_pretrained("planner-pcomf")
    v, lo, hi = np.float32(25.0), np.float64(40.0), 180
    assert p.plan(v, lo, hi) == pytest.approx(p.plan(25.0, 40.0, 180.0), abs=1e-9)
    for args, name in (((0.0, 40.0, 180.0), "speed"), ((25.0, 40.0, 40.0), "sx_min"),
                       ((25.0, np.nan, 180.0), "sx_min"), (("x", 40.0, 180.0), "speed")):  # fmt: skip
        with pytest.raises(ValueError, match=name):
            p.plan(*args)


def test_scalar_exhaustive_search_equals_the_array_path():
    rng = np.random.default_rng(3)
    v = rng.uniform(5.6, 33.3, 300)
    lo = rng.uniform(5, 240, 300)
    hi = np.minimum(lo + rng.uniform(0.5, 245, 300), 250.0)
    for a in (0.2943, 1.1772, 2.943):
        sx, ok = exhaustive_search(v, lo, hi, a)
        for i in range(0, 300, 7):
            s1, o1 = exhaustive_search(float(v[i]), float(lo[i]), np.float64(hi[i]), a)
            assert float(s1) == sx[i] and bool(o1) == ok[i]


def _two_pass_yj_inverse(x, lam):
    """The Yeo–Johnson inverse as two masked passes, term for term scikit-learn's."""
    eps = np.spacing(1.0)
    out = np.zeros_like(x)
    pos = x >= 0
    if abs(lam) < eps:
        out[pos] = np.exp(x[pos]) - 1.0
    else:
        out[pos] = np.power(x[pos] * lam + 1.0, 1.0 / lam) - 1.0
    if abs(lam - 2.0) > eps:
        out[~pos] = 1.0 - np.power(-(2.0 - lam) * x[~pos] + 1.0, 1.0 / (2.0 - lam))
    else:
        out[~pos] = 1.0 - np.exp(-x[~pos])
    return out


@pytest.mark.parametrize("lam", [-0.5, 0.0, 0.3, 1.0, 2.0, 2.18, 3.0])
def test_fast_yeo_johnson_inverse_is_the_two_pass_one_bit_for_bit(lam):
    from planner.inference.scaling import YeoJohnson

    t = YeoJohnson(lam, 1.0, 2.0)
    z = np.random.default_rng(0).normal(0.0, 3.0, 20_000)
    fast = t.inverse_transform(z)
    assert np.array_equal(fast, _two_pass_yj_inverse(t._bounded(z), lam))
    assert all(t.inverse_one(float(x)) == pytest.approx(r, rel=1e-12)
               for x, r in zip(z[:200], fast[:200]))  # fmt: skip


@pytest.mark.parametrize("lam", [-0.5, 0.3, 1.0, 2.0, 2.18, 3.0])
def test_log_form_inverse_is_the_inverse_floored_at_zero(lam):
    from planner.inference.scaling import YeoJohnson, log1p_inverse

    t, u = YeoJohnson(lam, 1.0, 2.0), YeoJohnson(0.4, -0.3, 1.5)
    z = np.random.default_rng(0).normal(0.0, 3.0, (2, 20_000))
    z[:, :3] = [-1e300, 1e300, 0.0]  # far past either bound, and S_x = 0
    coefficients = np.array([t.log1p_coefficients(), u.log1p_coefficients()]).T
    with np.errstate(over="ignore"):  # S_x beyond float64 is inf in both (the clamp takes it)
        got = np.expm1(log1p_inverse(z.copy(), coefficients))
        want = np.maximum(np.vstack([t.inverse_transform(z[0]), u.inverse_transform(z[1])]), 0)
    assert not np.isnan(got).any()
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    assert YeoJohnson(0.0, 1.0, 2.0).log1p_coefficients() is None


def _variants():
    """planner-pcomf rebuilt with every gate and P-head kind the plan-time path handles."""
    import dataclasses

    from planner.inference.gate import LogisticGate
    from planner.inference.heads import SpeedLaw

    p = planner.load_pretrained("planner-pcomf")
    g = p.gate
    rng = np.random.default_rng(1)
    quadratic = LogisticGate(
        np.array([20, 60, 180, 450, 1200, 3600, 4500, 11000, 33000.0]),
        np.array([8, 50, 60, 300, 1000, 2000, 5000, 9000, 20000.0]),
        rng.normal(0, 1, 9), 0.2, None, "quadratic", "density-ratio",
    )  # fmt: skip
    no_p = {k: v for k, v in p.weights.items() if not k.startswith("head_p.")}
    width = p.weights["head_b.weight"].shape[1]
    hidden = {  # an identity layer (h_K ≥ 0 after its ReLU) before the linear head
        **no_p,
        "head_p.0.weight": np.eye(width, dtype=np.float32),
        "head_p.0.bias": np.zeros(width, np.float32),
        "head_p.2.weight": p.weights["head_p.0.weight"],
        "head_p.2.bias": p.weights["head_p.0.bias"],
    }
    law = SpeedLaw(np.array([np.log(3.0), -0.1]), 3.0, 0.5)
    return {
        "constant gate": dataclasses.replace(p, gate=dataclasses.replace(g, constant_=0.7)),
        "quadratic gate": dataclasses.replace(p, gate=quadratic, tau=0.5),
        "tau 0": dataclasses.replace(p, tau=0.0),
        "tau 1": dataclasses.replace(p, tau=1.0),
        "hidden head": dataclasses.replace(p, weights=hidden, p_head="hidden"),
        "physics head": dataclasses.replace(p, weights=no_p, p_head="physics", law=law, yj_p=None),
        "single head": p.baseline_planner(),
        # λ = 0 has no log form: the power form is used (a λ < 0 P head has one; its bound).
        "lambda 0 B head": dataclasses.replace(p, yj_b=dataclasses.replace(p.yj_b, lambda_=0.0)),
        "lambda < 0 P head": dataclasses.replace(p, yj_p=dataclasses.replace(p.yj_p, lambda_=-0.4)),
    }


@pytest.mark.parametrize("kind", list(_variants()))
def test_every_gate_and_head_kind_matches_the_reference(kind):
    p = _variants()[kind]
    X = off_grid_scenarios(20_000, 3)
    ref = p._reference_details(X)
    d = p.plan_details(X)
    assert np.abs(d.sx - ref.sx).max() <= TOL_M
    assert np.array_equal(d.head, ref.head)
    assert np.abs(p.plan_batch(X) - ref.sx).max() <= TOL_M
    rows = X[::200]
    assert np.abs(np.array([p.plan(*r) for r in rows]) - ref.sx[::200]).max() <= TOL_M


def test_empty_batches_and_inputs_at_the_bounds_plan_finitely_and_beyond_them_are_refused():
    from lc_env.bounds import LENGTH, SPEED

    lo_v, hi_v, lo_x, hi_x = SPEED.minimum, SPEED.maximum, LENGTH.minimum, LENGTH.maximum
    for name in ("planner-pcomf", "planner-pcomf-plus", "benchmark-1"):
        p = planner.load_pretrained(name)
        assert p.plan_batch(np.zeros((0, 3))).shape == (0,)
        assert p.plan_details(np.zeros((0, 3))).sx.shape == (0,)
        assert p.predict(np.zeros((0, 3), np.float32))[0].shape == (0, 1)
        # The corners of the accepted range, far beyond the design range: the clamp holds
        # and nothing overflows (a RuntimeWarning fails here: pyproject's filterwarnings).
        X = np.array([[v, lo, hi] for v in (lo_v, hi_v) for lo, hi in
                      ((lo_x, hi_x), (lo_x, lo_x + 1e-9), (hi_x - 1, hi_x))])  # fmt: skip
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            sx = p.plan_batch(X)
            single = [p.plan(*row) for row in X]  # its own float64 path: round-off apart
        np.testing.assert_allclose(single, sx, rtol=1e-12)
        assert np.isfinite(sx).all() and (sx >= X[:, 1]).all() and (sx <= X[:, 2]).all()
        for bad, field in (([hi_v * (1 + 1e-15), 10, 200], "speed"),
                           ([30, 10, 1e39], "sx_max"), ([30, 1e-300, 200], "sx_min")):  # fmt: skip
            with pytest.raises(ValueError, match=rf"{field} must be in \["):
                p.plan_batch(np.array([bad]))
            with pytest.raises(ValueError, match=rf"{field} must be in \["):
                p.plan(*bad)


def test_the_blas_limit_is_shared_by_concurrent_callers_and_restored():
    import threading

    from threadpoolctl import threadpool_info

    before = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
    p = planner.load_pretrained("planner-pcomf")
    X = off_grid_scenarios(2_000, 0)
    want = p.plan_batch(X)
    got, errors = [], []

    def work():
        try:
            for _ in range(4):
                got.append(p.plan_batch(X))
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and all(np.array_equal(g, want) for g in got)
    after = [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]
    assert after == before


@pytest.mark.parametrize(
    "kwargs, match",
    [({"chunk_size": 0}, "chunk_size"), ({"resolution": 5e-324}, "MAX_CANDIDATES"),
     ({"resolution": 0.0}, "resolution")],
)  # fmt: skip
def test_scalar_exhaustive_search_checks_its_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        exhaustive_search(30.0, 10.0, 100.0, 1.0, **kwargs)


def test_long_batches_run_in_chunks_with_the_same_result(monkeypatch):
    from planner.inference import planners as planners_module

    X = off_grid_scenarios(5_000, 9)
    for name in ("planner-pcomf", "planner-pcomf-plus"):
        p = planner.load_pretrained(name)
        whole = p.plan_batch(X)
        monkeypatch.setattr(planners_module, "CHUNK_ROWS", 1_000)
        assert np.array_equal(p.plan_batch(X), whole)
        monkeypatch.undo()
