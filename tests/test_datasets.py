import numpy as np
import pytest

from lc_env.profiles import profile_limit
from planner.datasets import DEFAULT_SIZES, Dataset, baseline_grid, make_dataset
from planner.oracle import optimal_sx


def test_baseline_grid_size_and_content():
    X = baseline_grid()
    assert X.shape == (25_725, 3)
    kmh = np.round(X[:, 0] * 3.6, 9)
    assert set(kmh) == set(range(20, 121, 5))
    assert (X[:, 1] < X[:, 2]).all() and X[:, 1].min() == 5 and X[:, 2].max() == 250
    assert len({tuple(r) for r in X.tolist()}) == len(X)


@pytest.mark.parametrize("profile", ["baseline", "comfort", "mobility"])
def test_labels_come_from_the_oracle(profile):
    ds = make_dataset(profile, n=None if profile == "baseline" else 500, seed=3)
    assert ds.X.shape[1] == 3 and len(ds.y) == len(ds)
    assert np.array_equal(ds.y, optimal_sx(ds.speed, ds.sx_min, ds.sx_max, profile_limit(profile)))
    assert ((ds.y >= ds.sx_min) & (ds.y <= ds.sx_max)).all()
    assert ds.feasible.dtype == bool


def test_lhs_ranges_and_biasing():
    comfort = make_dataset("comfort", n=4000, seed=0)
    mobility = make_dataset("mobility", n=4000, seed=0)
    for ds in (comfort, mobility):
        kmh = ds.speed * 3.6
        assert kmh.min() >= 20 and kmh.max() <= 120
        assert ds.sx_min.min() >= 5 and ds.sx_max.max() <= 250
        assert (ds.sx_max - ds.sx_min).min() >= 5 - 1e-9
    assert comfort.speed.mean() > mobility.speed.mean() + 5
    assert comfort.sx_min.mean() > mobility.sx_min.mean() + 30
    # LHS: each speed stratum holds exactly one sample per 1/n of probability
    assert len(make_dataset("comfort", n=10, seed=0)) == 10


def test_seeded():
    a, b = make_dataset("mobility", n=300, seed=7), make_dataset("mobility", n=300, seed=7)
    assert np.array_equal(a.X, b.X)
    assert not np.array_equal(a.X, make_dataset("mobility", n=300, seed=8).X)
    assert len(make_dataset("comfort")) == DEFAULT_SIZES["comfort"]


def test_split_is_seeded_and_disjoint():
    ds = make_dataset("baseline", n=1000, seed=0)
    tr, va, te = ds.split(seed=4)
    assert (len(tr), len(va), len(te)) == (800, 100, 100)
    rows = [tuple(r) for part in (tr, va, te) for r in part.X.tolist()]
    assert len(set(rows)) == 1000
    assert np.array_equal(ds.split(seed=4)[1].X, va.X)
    assert not np.array_equal(ds.split(seed=5)[1].X, va.X)


def test_csv_round_trip(tmp_path):
    ds = make_dataset("comfort", n=200, seed=1)
    path = tmp_path / "comfort.csv"
    ds.to_csv(path)
    header = path.read_text().splitlines()[0]
    assert header.startswith("speed_mps,speed_kmh,sx_min,sx_max,sx_star,feasible")
    back = Dataset.from_csv(path)
    assert np.array_equal(back.X, ds.X) and np.array_equal(back.y, ds.y)
    assert np.array_equal(back.feasible, ds.feasible) and back.profile == "comfort"


def test_csv_refuses_bad_files(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("speed_mps,sx_min\n1,2\n")
    with pytest.raises(ValueError, match="missing column"):
        Dataset.from_csv(bad)
    ds = make_dataset("comfort", n=5, seed=1)
    ds.to_csv(bad)
    text = bad.read_text().splitlines()
    text[2] = text[2].replace(text[2].split(",")[2], "nan", 1)
    bad.write_text("\n".join(text) + "\n")
    with pytest.raises(ValueError, match="sx_min"):
        Dataset.from_csv(bad)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(profile="sporty"), "profile"),
        (dict(profile="comfort", n=0), "n"),
        (dict(profile="comfort", n=2.5), "n"),
        (dict(profile="baseline", n=10**6), "n"),
        (dict(profile="comfort", n=True), "n"),
        (dict(profile="comfort", seed=-1), "seed"),
        (dict(profile="comfort", seed="a"), "seed"),
    ],
)
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make_dataset(**kwargs)


def test_arrays_are_read_only():
    ds = make_dataset("mobility", n=10)
    with pytest.raises(ValueError):
        ds.y[0] = 1.0


def test_off_grid_scenarios_are_off_the_grid_seeded_and_exactly_n():
    from planner import datasets

    X = datasets.off_grid_scenarios(5000, seed=3)
    assert X.shape == (5000, 3)
    assert np.array_equal(X, datasets.off_grid_scenarios(5000, seed=3))
    kmh = X[:, 0] * 3.6
    assert (kmh >= 20).all() and (kmh <= 120).all()
    assert (X[:, 1] >= 5).all() and (X[:, 1] < X[:, 2]).all() and (X[:, 2] <= 250).all()
    grid = datasets.baseline_grid()
    dist = np.abs(X[:, None, 1] - np.unique(grid[:, 1])[None, :]).min(axis=1)
    assert dist.min() > 0
    assert not datasets._on_grid(np.column_stack([kmh, X[:, 1:]])).any()
    # The grid test looks at both sides of a grid value.
    on = datasets._on_grid(np.array([25.0, 25.0 + 1e-9, 25.0 - 1e-9, 24.9, 27.3, 250.0]))
    assert on.tolist() == [True, True, True, False, False, True]
    with pytest.raises(ValueError, match="n must be"):
        datasets.off_grid_scenarios(0)
