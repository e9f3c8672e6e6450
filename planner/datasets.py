"""The three training datasets of paper §IV.B, labelled by the oracle.

- ``baseline`` (0.12 g): the uniform grid. V_s from 20 to 120 km/h in 5 km/h steps, times every
  pair S_x,min < S_x,max from 5 to 250 m in 5 m steps: 21 × 1,225 = 25,725 rows.
- ``comfort`` (0.03 g) and ``mobility`` (0.30 g): Latin hypercube samples
  (``scipy.stats.qmc.LatinHypercube``) pushed through Beta-distribution quantile functions, the
  "distributional biasing" of Fig. 2b–c. Each of the three LHS coordinates u ∈ [0, 1) becomes

      V_s     = 20 km/h + 100 km/h · Beta⁻¹(u₀; a_v, b_v)
      S_x,min = 5 m + (245 m − w_min) · Beta⁻¹(u₁; a_lo, b_lo)
      S_x,max = S_x,min + w_min + (250 m − S_x,min − w_min) · Beta⁻¹(u₂; a_w, b_w)

  with w_min = 5 m (the grid's smallest range). The shape parameters are in
  :data:`SAMPLING_MARGINALS`: comfort leans to medium-to-high speeds (mean 87 km/h) and
  moderate-to-long distances; mobility is closer to uniform, leaning to medium-to-low speeds
  (mean 62 km/h) and short-to-moderate distances.

Columns of ``X`` are ``[speed (m/s), sx_min (m), sx_max (m)]``; ``y`` is S_x* (m) and
``feasible`` says whether the profile's limit can be met inside the range (DESIGN.md).

With ``tracking`` the labels are the optimum of the driven lane change instead
(:func:`lc_env.tracking.optimum.tracked_optimal_sx`: the shortest S_x on a 0.1 m grid whose lane
change, driven on the vehicle model by the tracking controller, meets the limit on the driven
peak |a_y|), and ``feasible`` says whether one does; the tracking settings are recorded in the
dataset, its CSV (a ``tracking`` column of JSON) and a trained planner's data source.
"""

from __future__ import annotations

import csv
import io
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from lc_env.constants import (
    DEFAULT_LANE_WIDTH,
    MPS_PER_KMH,
    SPEED_RANGE_KMH,
    SX_BOUNDS,
    mps_to_kmh,
)
from lc_env.families import FAMILIES
from lc_env.profiles import PROFILES, profile_limit
from lc_env.validation import as_float_array, require_choice, require_int
from planner.columns import ScenarioColumns
from planner.io import atomic_directory, atomic_write_text
from planner.oracle import optimal_sx_with_feasibility

__all__ = [
    "Dataset",
    "BetaMarginals",
    "SAMPLING_MARGINALS",
    "DEFAULT_SIZES",
    "KMH",
    "make_dataset",
    "tracking_dict",
    "baseline_grid",
    "lhs_scenarios",
    "off_grid_scenarios",
    "splits_from_source",
    "write_datasets",
]

KMH = MPS_PER_KMH
"""One km/h in m/s."""

SX_RANGE = SX_BOUNDS
MIN_WIDTH = 5.0
"""Smallest S_x,max − S_x,min sampled, m (the baseline grid's step)."""
GRID_STEP = 5.0
"""Step of the baseline grid in km/h (speed) and in m (S_x,min, S_x,max)."""
_ON_GRID_TOL = 1e-8  # km/h or m from a grid value: counts as on the grid


@dataclass(frozen=True)
class BetaMarginals:
    """Beta shape parameters (a, b) of the three LHS marginals: speed, S_x,min, width fraction."""

    speed: tuple[float, float]
    sx_min: tuple[float, float]
    width: tuple[float, float]

    def __post_init__(self) -> None:
        for name in ("speed", "sx_min", "width"):
            a, b = getattr(self, name)
            if not (np.isfinite(a) and np.isfinite(b) and a > 0 and b > 0):
                raise ValueError(f"{name} Beta parameters must be finite and > 0, got {(a, b)!r}")


SAMPLING_MARGINALS = MappingProxyType(
    {
        # Medium-to-high speeds, moderate-to-long distances (Fig. 2b).
        "comfort": BetaMarginals(speed=(4.0, 2.0), sx_min=(2.5, 2.0), width=(2.0, 1.6)),
        # Near-uniform, stronger at medium-to-low speeds and short-to-moderate distances (Fig. 2c).
        "mobility": BetaMarginals(speed=(1.4, 1.9), sx_min=(1.2, 2.2), width=(1.2, 1.8)),
    }
)

DEFAULT_SIZES = MappingProxyType({"baseline": 25_725, "comfort": 5_000, "mobility": 5_000})
"""Row counts when ``n`` is None. The baseline grid is fixed by the paper; the LHS sizes are ours."""


@dataclass(frozen=True, eq=False)
class Dataset(ScenarioColumns):
    """A labelled set of lane-change scenarios.

    Attributes:
        profile: profile name the labels were computed for.
        a_lim: its peak lateral-acceleration limit, m/s².
        lane_width: S_y used for the labels, m.
        X: (N, 3) float64, columns speed (m/s), sx_min (m), sx_max (m).
        y: (N,) float64, S_x* (m).
        feasible: (N,) bool, whether ``a_lim`` can be met inside [sx_min, sx_max].
        family: the trajectory family whose optimum the labels are (``"cubic"``, the paper's,
            or ``"quintic"``; :mod:`lc_env.families`).
        tracking: None (the labels are the planned curve's closed-form optimum), or the
            tracking settings whose driven optimum they are, as plain data
            (:meth:`lc_env.tracking.simulate.TrackingConfig.to_dict`; a mapping of its fields,
            ``"st"`` or ``"ks"`` is taken and stored so).
    """

    profile: str
    a_lim: float
    lane_width: float
    X: np.ndarray
    y: np.ndarray
    feasible: np.ndarray
    family: str = "cubic"
    tracking: Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "tracking", tracking_dict(self.tracking))
        if self.X.ndim != 2 or self.X.shape[1] != 3:
            raise ValueError(f"X must have shape (N, 3), got {self.X.shape}")
        n = self.X.shape[0]
        if self.y.shape != (n,) or self.feasible.shape != (n,):
            raise ValueError(
                f"y and feasible must have shape ({n},), got {self.y.shape} and {self.feasible.shape}"
            )
        require_choice("family", self.family, tuple(FAMILIES))
        for arr in (self.X, self.y, self.feasible):
            arr.setflags(write=False)

    def subset(self, index: np.ndarray) -> Dataset:
        """Rows ``index`` (an integer or boolean array) as a new dataset."""
        return Dataset(
            self.profile,
            self.a_lim,
            self.lane_width,
            self.X[index].copy(),
            self.y[index].copy(),
            self.feasible[index].copy(),
            self.family,
            self.tracking,
        )

    def split(
        self, seed: int = 0, fractions: tuple[float, float, float] = (0.8, 0.1, 0.1)
    ) -> tuple[Dataset, Dataset, Dataset]:
        """Seeded random train / validation / test split (paper §IV.A: 80/10/10).

        Sizes are ``round(f_train N)``, ``round(f_val N)`` and the rest.
        """
        f = as_float_array("fractions", fractions)
        if f.shape != (3,) or (f < 0).any() or abs(f.sum() - 1.0) > 1e-9:
            raise ValueError(
                f"fractions must be three non-negative numbers summing to 1, got {fractions!r}"
            )
        n = len(self)
        order = np.random.default_rng(seed).permutation(n)
        n_train = int(round(f[0] * n))
        n_val = int(round(f[1] * n))
        return (
            self.subset(np.sort(order[:n_train])),
            self.subset(np.sort(order[n_train : n_train + n_val])),
            self.subset(np.sort(order[n_train + n_val :])),
        )

    # CSV: SI units, named columns, plus km/h for readability. Floats use repr() so a load
    # reproduces the arrays bit for bit.
    COLUMNS = (
        "speed_mps",
        "speed_kmh",
        "sx_min",
        "sx_max",
        "sx_star",
        "feasible",
        "profile",
        "a_lim",
        "lane_width",
    )

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write the dataset to ``path`` as CSV with a header, atomically."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        # family, tracking: optional on reading; tracking written only when the labels are
        # driven, so a planned dataset's file is what it always was.
        tracked = () if self.tracking is None else (_tracking_json(self.tracking),)
        writer.writerow((*self.COLUMNS, "family", *(("tracking",) if tracked else ())))
        for (v, lo, hi), ys, ok in zip(self.X.tolist(), self.y.tolist(), self.feasible.tolist()):
            writer.writerow(
                [
                    repr(v),
                    repr(mps_to_kmh(v)),
                    repr(lo),
                    repr(hi),
                    repr(ys),
                    int(ok),
                    self.profile,
                    repr(self.a_lim),
                    repr(self.lane_width),
                    self.family,
                    *tracked,
                ]
            )
        atomic_write_text(path, buf.getvalue())

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str]) -> Dataset:
        """Read a CSV written by :meth:`to_csv`; refuses missing columns and bad values."""
        path = Path(path)
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in cls.COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise ValueError(f"{path}: missing column(s) {', '.join(missing)}")
            rows = list(reader)
        if not rows:
            raise ValueError(f"{path}: no rows")
        profiles = {r["profile"] for r in rows}
        if len(profiles) != 1:
            raise ValueError(f"{path}: expected one profile, found {sorted(profiles)}")

        def column(name: str) -> np.ndarray:
            values = [r[name] for r in rows]
            try:
                return as_float_array(name, [float(x) for x in values])
            except ValueError as exc:
                raise ValueError(f"{path}: column {name}: {exc}") from None

        X = np.column_stack([column("speed_mps"), column("sx_min"), column("sx_max")])
        families = {r.get("family") or "cubic" for r in rows}  # files before 0.3 have none
        if len(families) != 1 or not families <= set(FAMILIES):
            raise ValueError(f"{path}: column family: expected one of {', '.join(FAMILIES)}, "
                             f"found {sorted(families)}")  # fmt: skip
        trackings = {r.get("tracking") or "" for r in rows}
        if len(trackings) != 1:
            raise ValueError(f"{path}: column tracking: expected one value, found "
                             f"{len(trackings)}")  # fmt: skip
        text = trackings.pop()
        try:
            tracking = tracking_dict(json.loads(text)) if text else None
        except (ValueError, TypeError) as exc:  # (json's errors are ValueErrors)
            raise ValueError(f"{path}: column tracking: {exc}") from None
        return cls(
            profile=profiles.pop(),
            a_lim=float(column("a_lim")[0]),
            lane_width=float(column("lane_width")[0]),
            X=X,
            y=column("sx_star"),
            feasible=column("feasible").astype(bool),
            family=families.pop(),
            tracking=tracking,
        )


def tracking_dict(tracking: object) -> dict[str, Any] | None:
    """``tracking`` (None, ``"st"``, ``"ks"``, a ``TrackingConfig`` or a mapping of its fields)
    as plain data, checked (None stays None)."""
    if tracking is None:
        return None
    from lc_env.tracking.simulate import tracking_config

    cfg = tracking_config(tracking)
    return None if cfg is None else cfg.to_dict()  # ("none": no tracking)


def _tracking_json(tracking: Mapping[str, Any]) -> str:
    return json.dumps(tracking, sort_keys=True, separators=(",", ":"))


MAX_ROWS = 10_000_000
"""Most rows a dataset or scenario draw may have (about 1 GB while it is built)."""


def baseline_grid() -> np.ndarray:
    """The paper's uniform grid as an (25725, 3) array [speed m/s, sx_min m, sx_max m]."""
    speeds = np.arange(20, 121, 5, dtype=np.float64) * KMH
    dists = np.arange(5, 251, 5, dtype=np.float64)
    lo_idx, hi_idx = np.triu_indices(dists.size, k=1)
    pairs = np.column_stack([dists[lo_idx], dists[hi_idx]])
    return np.column_stack([np.repeat(speeds, len(pairs)), np.tile(pairs, (speeds.size, 1))])


def _on_grid(values: np.ndarray) -> np.ndarray:
    """Whether each value (km/h or m) is within the tolerance of a multiple of the grid step,
    on either side (24.999999999 is on the grid as much as 25.000000001)."""
    return np.abs(values - GRID_STEP * np.round(values / GRID_STEP)) <= _ON_GRID_TOL


def off_grid_scenarios(n: int, seed: int = 0) -> np.ndarray:
    """``n`` scenarios [speed m/s, sx_min m, sx_max m] off the baseline grid, for evaluation.

    V_s is uniform in 20–120 km/h and (sx_min, sx_max) an ordered pair uniform in [5, 250] m, so
    they fall between the grid's 5 km/h / 5 m values; the (measure-zero) draws with a coordinate
    within 1e-8 km/h or m of a grid value, or with sx_min = sx_max, are dropped and redrawn.
    Unlike the DESIGN.md ``synthetic`` source there is no 0.30 g acceptance test. Seeded.
    """
    n = require_int("n", n, minimum=1, maximum=MAX_ROWS)
    rng = np.random.default_rng(seed)
    parts, have = [], 0
    while have < n:
        m = n - have
        speed_kmh = rng.uniform(*SPEED_RANGE_KMH, m)
        pair = np.sort(rng.uniform(*SX_RANGE, (m, 2)), axis=1)
        keep = ~_on_grid(np.column_stack([speed_kmh, pair])).any(axis=1) & (pair[:, 0] < pair[:, 1])
        parts.append(np.column_stack([speed_kmh * KMH, pair])[keep])
        have += int(keep.sum())
    return np.concatenate(parts)[:n]


def lhs_scenarios(marginals: BetaMarginals, n: int, seed: int = 0) -> np.ndarray:
    """``n`` scenarios [speed m/s, sx_min m, sx_max m] by Latin hypercube with Beta marginals."""
    # scipy.stats takes a second or two to import: loaded here, not for every reader of a CSV.
    from scipy.stats import beta, qmc

    n = require_int("n", n, minimum=1, maximum=MAX_ROWS)
    u = qmc.LatinHypercube(d=3, seed=np.random.default_rng(seed)).random(n)
    v_lo, v_hi = SPEED_RANGE_KMH
    s_lo, s_hi = SX_RANGE
    speed = (v_lo + (v_hi - v_lo) * beta.ppf(u[:, 0], *marginals.speed)) * KMH
    sx_min = s_lo + (s_hi - s_lo - MIN_WIDTH) * beta.ppf(u[:, 1], *marginals.sx_min)
    sx_max = sx_min + MIN_WIDTH + (s_hi - sx_min - MIN_WIDTH) * beta.ppf(u[:, 2], *marginals.width)
    return np.column_stack([speed, sx_min, sx_max])


def make_dataset(
    profile: str,
    n: int | None = None,
    seed: int = 0,
    *,
    lane_width: float = DEFAULT_LANE_WIDTH,
    marginals: BetaMarginals | None = None,
    family: str = "cubic",
    tracking: object = None,
    workers: int = 1,
) -> Dataset:
    """Build one of the three datasets, labelled with the closed-form oracle (or, with
    ``tracking``, the tracked optimum).

    Args:
        profile: ``"baseline"``, ``"comfort"`` or ``"mobility"``.
        n: rows. None gives :data:`DEFAULT_SIZES`. For ``baseline`` a smaller ``n`` takes a seeded
            random subset of the grid (for quick experiments); it cannot exceed the grid.
        seed: seeds the LHS draw (or the baseline subset).
        lane_width: S_y, m.
        marginals: override the Beta marginals of an LHS profile.
        family: label with the optimum of this trajectory family (``"cubic"``, the paper's, or
            ``"quintic"``, whose S_x* is √((10/√3)/6) ≈ 0.981 times the cubic's where the limit
            binds inside the range).
        tracking: None (the planned curve's optimum), or how the lane change is driven
            (``"st"``, ``"ks"``, a ``TrackingConfig`` or a mapping of its fields): label with
            the driven lane change's optimum (module docstring).
        workers: processes labelling by the tracked optimum (:func:`planner.labels.
            tracked_labels`; any number gives the same labels).
    """
    require_choice("profile", profile, PROFILES)
    tracking = tracking_dict(tracking)
    require_choice("family", family, tuple(FAMILIES))
    if n is not None:
        n = require_int("n", n, minimum=1, maximum=MAX_ROWS)
    seed = require_int("seed", seed, minimum=0)
    a_lim = profile_limit(profile)
    if profile == "baseline":
        if marginals is not None:
            raise ValueError("marginals apply to the LHS profiles, not to the baseline grid")
        X = baseline_grid()
        if n is not None:
            if n > len(X):
                raise ValueError(f"n must be <= {len(X)} for the baseline grid, got {n!r}")
            keep = np.sort(np.random.default_rng(seed).choice(len(X), size=n, replace=False))
            X = X[keep]
    else:
        m = marginals if marginals is not None else SAMPLING_MARGINALS[profile]
        X = lhs_scenarios(m, DEFAULT_SIZES[profile] if n is None else n, seed)
    if tracking is None:
        y, feasible = optimal_sx_with_feasibility(
            X[:, 0], X[:, 1], X[:, 2], a_lim, lane_width, family=family
        )
    else:
        from planner.labels import tracked_labels

        y, feasible = tracked_labels(X, a_lim, float(lane_width), family=family,
                                     tracking=tracking, workers=workers)  # fmt: skip
    return Dataset(profile, a_lim, float(lane_width), X, y, feasible, family, tracking)


def splits_from_source(
    source: Mapping[str, Any], workers: int = 1
) -> tuple[Dataset, Dataset, Dataset]:
    """Train / validation / test splits of the dataset a source record describes.

    ``source`` is what a trained planner records of its data (``profile``, ``n``, ``seed``,
    ``split_seed``, ``lane_width``, and ``family`` and ``tracking`` where not the defaults; see
    :meth:`planner.training.DataSpec.source`), so the exact splits can be regenerated from an
    artifact's metadata alone. A dataset labelled by the tracked optimum takes a minute or two
    to label: it is made once per process (``workers`` processes label it, as
    :func:`make_dataset`'s).
    """
    if source.get("tracking") is None:
        return _splits(_source_key(source), 1)
    return _tracked_splits(_source_key(source), workers)


def _source_key(source: Mapping[str, Any]) -> str:
    return json.dumps(dict(source), sort_keys=True)


def _splits(key: str, workers: int) -> tuple[Dataset, Dataset, Dataset]:
    source = json.loads(key)
    ds = make_dataset(
        source["profile"],
        n=source.get("n"),
        seed=int(source.get("seed", 0)),
        lane_width=float(source.get("lane_width", DEFAULT_LANE_WIDTH)),
        family=source.get("family", "cubic"),
        tracking=source.get("tracking"),
        workers=workers,
    )
    return ds.split(int(source.get("split_seed", 0)))


_TRACKED_SPLITS: dict[str, tuple[Dataset, Dataset, Dataset]] = {}
"""Tracked datasets made in this process, by source (the first ones dropped beyond 8): their
arrays are read-only, so handing out the same ones is safe."""


def _tracked_splits(key: str, workers: int) -> tuple[Dataset, Dataset, Dataset]:
    # Keyed on the data alone: the number of workers changes no label.
    if key not in _TRACKED_SPLITS:
        if len(_TRACKED_SPLITS) >= 8:
            _TRACKED_SPLITS.pop(next(iter(_TRACKED_SPLITS)))
        _TRACKED_SPLITS[key] = _splits(key, workers)
    return _TRACKED_SPLITS[key]


def write_datasets(datasets: Mapping[str, Dataset], out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write each dataset as ``<name>.csv`` into directory ``out_dir``; all files appear
    together or not at all (an earlier ``out_dir`` survives a failure). Returns the paths."""
    with atomic_directory(out_dir, "datasets") as tmp:
        for name, ds in datasets.items():
            ds.to_csv(tmp / f"{name}.csv")
    return [Path(out_dir) / f"{name}.csv" for name in datasets]
