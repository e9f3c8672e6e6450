"""The planners: a trained MLP evaluated with numpy only (no torch, no scikit-learn).

:class:`GatedPlanner` is the paper's planner (backbone, B and P heads, error-winner gate);
:class:`SingleHeadPlanner` is a single-head MLP (Benchmarks 1–3, and stage 1 alone). Both
take inputs X = [speed (m/s), sx_min (m), sx_max (m)], return S_x in metres, always clamped into
[sx_min, sx_max], and offer Stable-Baselines3's ``predict`` for ``LaneChange-v0`` observations,
mapping S_x onto actions with :func:`lc_env.actions.sx_to_action` (the environment's own map).

Two numpy paths evaluate the network. ``features`` and ``head_predictions`` are the reference:
float64 from the stored float32 weights, equal to the torch network (run in float64) to
round-off, and what training and analysis use. ``plan``, ``plan_batch``, ``plan_details`` and
``predict`` go through the prepared plan-time path of :mod:`planner.inference.compiled`
(scaler folded into the first layer, float32 products in cache-sized blocks that keep BLAS on one
thread, a scalar path for one scenario), which agrees with the reference to well under 1e-3 m.
:func:`load_planner` reads an artifact (:mod:`planner.inference.artifact`) and
``planner.save(path)`` writes one.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lc_env.actions import sx_to_action
from lc_env.bounds import LENGTH, SPEED
from lc_env.observation import observation_to_si
from lc_env.validation import (
    REAL_SCALAR_TYPES,
    as_float_array,
    require_choice,
)
from planner.inference.artifact import (
    META_FILE,
    ArtifactContents,
    read_planner_artifact,
    write_planner_artifact,
)
from planner.inference.compiled import CompiledNetwork, compile_planner
from planner.inference.gate import LogisticGate, chooses_p, logit_threshold
from planner.inference.heads import P_HEAD_KINDS, SpeedLaw
from planner.inference.inputs import validate_inputs, validated_columns, validated_scenario
from planner.inference.scaling import RobustScaler, YeoJohnson
from planner.io import json_number, reading_artifact

__all__ = ["GatedPlanner", "SingleHeadPlanner", "PlanDetails", "validate_inputs", "load_planner"]


@dataclass(frozen=True, eq=False)
class PlanDetails:
    """Per-input record of a planning call, all arrays of shape (N,).

    Attributes:
        sx: the planned S_x, m, inside [sx_min, sx_max].
        sx_raw: the chosen head's output before clamping, m.
        clamped: whether ``sx_raw`` lay outside [sx_min, sx_max].
        head: the head used: ``"B"`` or ``"P"`` (gated planner) or ``"single"``.
        gate_probability: P_P(u) of the gate, or None for a single-head planner.
    """

    sx: np.ndarray
    sx_raw: np.ndarray
    clamped: np.ndarray
    head: np.ndarray
    gate_probability: np.ndarray | None = None


def _linear_layers(weights: Mapping[str, np.ndarray], prefixes: list[str]) -> list[tuple]:
    layers = []
    for p in prefixes:
        try:
            W = np.asarray(weights[f"{p}.weight"], dtype=np.float64)
            b = np.asarray(weights[f"{p}.bias"], dtype=np.float64)
        except KeyError as exc:
            raise ValueError(f"weights lack tensor {exc.args[0]!r}") from None
        if W.ndim != 2 or b.shape != (W.shape[0],):
            raise ValueError(f"tensor {p}: weight {W.shape} and bias {b.shape} do not fit")
        if not (np.isfinite(W).all() and np.isfinite(b).all()):
            raise ValueError(f"tensor {p} has non-finite values")
        layers.append((W, b))
    for (W0, _), (W1, _) in zip(layers, layers[1:]):
        if W1.shape[1] != W0.shape[0]:
            raise ValueError(f"layer widths do not chain: {W0.shape} then {W1.shape}")
    return layers


def _backbone_prefixes(weights: Mapping[str, np.ndarray]) -> list[str]:
    n = len([k for k in weights if k.startswith("backbone.") and k.endswith(".weight")])
    if n == 0:
        raise ValueError("weights lack the backbone")
    return [f"backbone.{3 * i}" for i in range(n)]


def _head_prefixes(weights: Mapping[str, np.ndarray], head: str) -> list[str]:
    if head == "b":
        return ["head_b"]
    # head_p.0, head_p.2, ... : the Linear layers of an nn.Sequential with ReLUs between.
    idx = sorted(
        int(k.split(".")[1])
        for k in weights
        if k.startswith("head_p.") and k.endswith(".weight") and k.split(".")[1].isdigit()
    )
    if not idx:
        raise ValueError("weights lack the P head (head_p.* tensors)")
    return [f"head_p.{i}" for i in idx]


def _infer_p_head(weights: Mapping[str, np.ndarray]) -> str:
    """The P head kind of a format-1 artifact, which did not record it: linear or hidden."""
    return "hidden" if "head_p.2.weight" in weights else "linear"


def _mlp(layers: list[tuple], h: np.ndarray, relu_last: bool) -> np.ndarray:
    for i, (W, b) in enumerate(layers):
        h = h @ W.T + b
        if relu_last or i < len(layers) - 1:
            h = np.maximum(h, 0.0)
    return h


CHUNK_ROWS = 1 << 18
"""Rows :meth:`_PlannerBase.plan_batch` plans at a time (262,144: a few tens of MB)."""


class _PlannerBase:
    """Shared machinery: input checks, the numpy backbone, clamping, SB3 ``predict``, saving."""

    kind: str
    input_scaler: RobustScaler
    weights: Mapping[str, np.ndarray]
    metadata: dict[str, Any]
    # Set by _build (with object.__setattr__: the planners are frozen dataclasses).
    _backbone: list[tuple[np.ndarray, np.ndarray]]
    _heads: dict[str, list[tuple[np.ndarray, np.ndarray]]]
    _net: CompiledNetwork

    def _build(self, head_inputs: Mapping[str, int]) -> None:
        """Check and cache the layers; ``head_inputs`` maps each head to its input width beyond
        the backbone's output (0, or 3 for a head that also sees x̃)."""
        names = _backbone_prefixes(self.weights)
        backbone = _linear_layers(self.weights, names)
        if backbone[0][0].shape[1] != 3:
            raise ValueError(f"backbone input width must be 3, got {backbone[0][0].shape[1]}")
        width = backbone[-1][0].shape[0]
        heads = {}
        used = set(names)
        for h, extra in head_inputs.items():
            prefixes = _head_prefixes(self.weights, h)
            used.update(prefixes)
            layers = _linear_layers(self.weights, prefixes)
            if layers[0][0].shape[1] != width + extra or layers[-1][0].shape[0] != 1:
                raise ValueError(f"head {h.upper()} does not fit the backbone")
            heads[h] = layers
        unused = sorted(set(self.weights) - {f"{p}.{t}" for p in used for t in ("weight", "bias")})
        if unused:  # a tensor nothing reads is a sign of the wrong file or a tampered one
            raise ValueError(f"weights hold tensors this planner does not use: {unused[:5]}")
        object.__setattr__(self, "_backbone", backbone)
        object.__setattr__(self, "_heads", heads)
        for arr in self.weights.values():
            if isinstance(arr, np.ndarray):
                arr.setflags(write=False)
        object.__setattr__(self, "_net", compile_planner(self))

    # -- numpy network -------------------------------------------------------------------
    def features(self, X: Any) -> np.ndarray:
        """Backbone output h_K, (N, width), for inputs X (N, 3) in SI units."""
        return _mlp(self._backbone, self.input_scaler.transform(validate_inputs(X)), True)

    def _head_transformed(self, h: np.ndarray, head: str) -> np.ndarray:
        return _mlp(self._heads[head], h, False)[:, 0]

    # -- public API ----------------------------------------------------------------------
    def plan_details(self, X: Any) -> PlanDetails:  # pragma: no cover - overridden
        raise NotImplementedError

    def plan_batch(self, X: Any) -> np.ndarray:
        """S_x (m), shape (N,), for X of shape (N, 3) [speed m/s, sx_min m, sx_max m]."""
        return self._plan_columns(validated_columns(X))

    def _plan_columns(self, XT: np.ndarray) -> np.ndarray:
        """S_x (m) for validated XT (3, N): the plan-time path, or the float64 reference where
        it is not finite (inputs so large that float32 overflows). Batches longer than
        :data:`CHUNK_ROWS` run chunk by chunk, so the working memory is one chunk's beyond the
        validated input and the result (measured for 10⁷ rows: 33.5 bytes a row in all for
        planner-pcomf, 37.7 for planner-pcomf-plus; docs/performance.md)."""
        n = XT.shape[1]
        if n <= CHUNK_ROWS:
            return self._plan_chunk(XT)
        out = np.empty(n)
        for s in range(0, n, CHUNK_ROWS):
            e = min(n, s + CHUNK_ROWS)
            out[s:e] = self._plan_chunk(np.ascontiguousarray(XT[:, s:e]), s)
        return out

    def _plan_chunk(self, XT: np.ndarray, offset: int = 0) -> np.ndarray:
        sx = self._net.plan_batch(XT)
        for row in np.flatnonzero(~np.isfinite(sx)):  # each alone: its plan depends on it only
            sx[row] = self._reference_details(np.ascontiguousarray(XT[:, row][None, :])).sx[0]
            if np.isnan(sx[row]):  # a broken planner: say so rather than return NaN
                raise ValueError(
                    f"{self.name}: the planner gives NaN for X[{offset + row}] = {XT[:, row].tolist()}"
                )
        return sx

    def _with_reference_rows(self, d: PlanDetails, X: np.ndarray, bad: np.ndarray) -> PlanDetails:
        """``d`` with each row where ``bad`` recomputed on the float64 reference path, alone (a
        row whose prepared outputs overflow, for inputs near float64's range): a row's plan
        then depends on that row only, whatever else overflows in its batch."""
        for row in np.flatnonzero(bad):
            one = self._reference_details(np.ascontiguousarray(X[row : row + 1]))
            d.sx[row], d.sx_raw[row], d.clamped[row] = one.sx[0], one.sx_raw[0], one.clamped[0]
            d.head[row] = one.head[0]
            if d.gate_probability is not None and one.gate_probability is not None:
                d.gate_probability[row] = one.gate_probability[0]
        return d

    def _reference_details(self, X: np.ndarray) -> PlanDetails:  # pragma: no cover - overridden
        raise NotImplementedError

    def plan(self, speed: float, sx_min: float, sx_max: float) -> float:
        """S_x (m) for one scenario: speed m/s, feasible range [sx_min, sx_max] m."""
        # Scalar fast path for the common, valid case; anything else goes through the named
        # checks (planner.inference.inputs.validated_scenario) and the batch path.
        if (
            type(speed) in REAL_SCALAR_TYPES
            and type(sx_min) in REAL_SCALAR_TYPES
            and type(sx_max) in REAL_SCALAR_TYPES
        ):
            try:
                v, lo, hi = float(speed), float(sx_min), float(sx_max)
            except OverflowError:  # an int beyond float: the named checks word it
                v = lo = hi = math.nan
            if SPEED.contains(v) and LENGTH.minimum <= lo < hi <= LENGTH.maximum:
                try:
                    sx = self._net.plan_one(v, lo, hi)
                except OverflowError:  # a head's output beyond float: the reference path clamps
                    sx = math.nan
                if math.isfinite(sx):
                    return float(sx)
                return float(self._reference_details(np.array([[v, lo, hi]])).sx[0])
        row = validated_scenario(speed, sx_min, sx_max)
        return float(self.plan_batch(np.array([row], dtype=np.float64))[0])

    def head_used(self, X: Any) -> np.ndarray:
        """The head that plans each row: array of ``"B"``/``"P"`` (or ``"single"``)."""
        return self.plan_details(X).head

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Stable-Baselines3 policy interface for ``LaneChange-v0`` observations.

        Args:
            observation: [speed, sx_min, sx_max], shape (3,) or (N, 3) (a vectorised env),
                either observation the environment emits: SI (m/s, m, m) or ``"scaled"``
                onto [-1, 1] (recognised by its values, :mod:`lc_env.observation`).
            state, episode_start: passed through / ignored (the planner has no memory).
            deterministic: ignored; planning is deterministic.

        Returns:
            ``(action, state)``: float32 actions in [-1, 1] of shape (1,) or (N, 1).
        """
        single = np.ndim(observation) == 1
        XT = validated_columns(observation_to_si(observation))
        sx = self._plan_columns(XT)
        X = XT.T
        action = sx_to_action(sx, X[:, 1], X[:, 2]).astype(np.float32)[:, None]
        return (action[0] if single else action), state

    def artifact_fields(self) -> dict[str, Any]:  # pragma: no cover - overridden
        raise NotImplementedError

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write this planner to directory ``path`` (:mod:`planner.inference.artifact`),
        atomically: an earlier artifact there survives a failure."""
        write_planner_artifact(path, self.kind, self.weights, self.artifact_fields(), self.metadata)

    def write_files(self, directory: str | os.PathLike[str]) -> None:
        """Write this planner's artifact files straight into the existing ``directory`` (for a
        writer that builds a larger output in its own temporary directory and swaps it in)."""
        write_planner_artifact(directory, self.kind, self.weights, self.artifact_fields(),
                               self.metadata, into_existing=True)  # fmt: skip

    @property
    def name(self) -> str:
        return str(self.metadata.get("name", self.kind))

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"


def _clamp(raw: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = X[:, 1], X[:, 2]
    sx = np.clip(raw, lo, hi)
    return sx, (raw < lo) | (raw > hi)


@dataclass(frozen=True, eq=False, repr=False)
class SingleHeadPlanner(_PlannerBase):
    """A single-head MLP planner (Benchmarks 1–3; also the stage-1 network).

    Attributes:
        input_scaler: the robust scaler of eq. (13).
        target: the Yeo–Johnson transform of its training targets.
        weights: float32 arrays ``backbone.*`` and ``head_b.*`` (see :mod:`planner.training.model`).
        metadata: JSON-ready provenance (name, data, training config, metrics).
    """

    input_scaler: RobustScaler
    target: YeoJohnson
    weights: Mapping[str, np.ndarray]
    metadata: dict[str, Any] = field(default_factory=dict)
    kind = "single"

    def __post_init__(self) -> None:
        self._build({"b": 0})

    def predict_raw(self, X: Any) -> np.ndarray:
        """The head's output (m) before clamping, shape (N,)."""
        h = self.features(X)
        return self.target.inverse_transform(self._head_transformed(h, "b"))

    def plan_details(self, X: Any) -> PlanDetails:
        XT = validated_columns(X)
        X = XT.T
        raw = self._net.evaluate(XT)[0]
        with np.errstate(invalid="ignore"):  # rows that overflow are recomputed below
            sx, clamped = _clamp(raw, X)
        d = PlanDetails(sx, raw, clamped, np.full(len(sx), "single"), None)
        return self._with_reference_rows(d, X, ~np.isfinite(raw))

    def _reference_details(self, X: np.ndarray) -> PlanDetails:
        """:meth:`plan_details` on the float64 reference path, for validated X (N, 3)."""
        raw = self.predict_raw(X)
        sx, clamped = _clamp(raw, X)
        return PlanDetails(sx, raw, clamped, np.full(len(sx), "single"), None)

    def artifact_fields(self) -> dict[str, Any]:
        return {"input_scaler": self.input_scaler.to_dict(), "target": self.target.to_dict()}

    @classmethod
    def from_artifact(cls, a: ArtifactContents) -> SingleHeadPlanner:
        f = a.fields
        return cls(
            RobustScaler.from_dict(f["input_scaler"]),
            YeoJohnson.from_dict(f["target"]),
            a.tensors,
            a.metadata,
        )


@dataclass(frozen=True, eq=False, repr=False)
class GatedPlanner(_PlannerBase):
    """The dual-head gated planner (paper §III.C–D).

    Attributes:
        input_scaler: the robust scaler of eq. (13), fitted on the baseline training split.
        yj_b, yj_p: Yeo–Johnson transforms of the B and P domains (eq. 19); ``yj_p`` is None
            for a ``physics`` P head, which works in metres.
        weights: float32 arrays ``backbone.*``, ``head_b.*`` and (network P heads) ``head_p.*``.
        gate: the logistic gate P_P(u) (error-winner or density-ratio,
            :mod:`planner.inference.gate`).
        tau: the threshold τ: the P head plans where P_P(u) > τ (eq. 24).
        metadata: JSON-ready provenance (name, data, training config, metrics).
        p_head: the P head's kind, one of :data:`~planner.inference.heads.P_HEAD_KINDS`
            (``""``: read from the tensors, linear or hidden, as format-1 artifacts need).
        law: the :class:`~planner.inference.heads.SpeedLaw` of a ``physics`` P head, else None.
    """

    input_scaler: RobustScaler
    yj_b: YeoJohnson
    yj_p: YeoJohnson | None
    weights: Mapping[str, np.ndarray]
    gate: LogisticGate
    tau: float
    metadata: dict[str, Any] = field(default_factory=dict)
    p_head: str = ""
    law: SpeedLaw | None = None
    kind = "gated"

    def __post_init__(self) -> None:
        tau = float(as_float_array("tau", self.tau))
        if not 0.0 <= tau <= 1.0:
            raise ValueError(f"tau must be in [0, 1], got {tau!r}")
        object.__setattr__(self, "tau", tau)
        kind = self.p_head or _infer_p_head(self.weights)
        require_choice("p_head", kind, P_HEAD_KINDS)
        object.__setattr__(self, "p_head", kind)
        has_p_tensors = any(k.startswith("head_p.") for k in self.weights)
        if kind == "physics":
            if not isinstance(self.law, SpeedLaw):
                raise ValueError("a physics P head needs law, a SpeedLaw")
            if has_p_tensors:
                raise ValueError("a physics P head has no head_p.* tensors")
            self._build({"b": 0})
            return
        if self.law is not None:
            raise ValueError(f"law applies to a physics P head only, not to {kind!r}")
        if not isinstance(self.yj_p, YeoJohnson):
            raise ValueError(f"a {kind} P head needs yj_p, the P domain's Yeo-Johnson transform")
        self._build({"b": 0, "p": 3 if kind == "residual" else 0})
        n_layers = len(self._heads["p"])
        if (
            (kind == "linear" and n_layers != 1)
            or (kind == "hidden" and n_layers != 2)
            or (kind == "residual" and n_layers < 2)
        ):
            raise ValueError(f"a {kind} P head cannot have {n_layers} layers")

    def head_predictions(self, X: Any) -> tuple[np.ndarray, np.ndarray]:
        """Both heads' outputs (m) before clamping: ``(sx_B, sx_P)``, each (N,)."""
        X = validate_inputs(X)
        xt = self.input_scaler.transform(X)
        h = _mlp(self._backbone, xt, True)
        sx_b = self.yj_b.inverse_transform(self._head_transformed(h, "b"))
        if self.p_head == "physics":
            assert self.law is not None  # __post_init__ checked it
            return sx_b, self.law.sx(X[:, 0])
        assert self.yj_p is not None  # __post_init__ checked it
        if self.p_head == "residual":
            base = self.yj_p.transform(np.clip(sx_b, X[:, 1], X[:, 2]))
            yp = base + self._head_transformed(np.hstack([h, xt]), "p")
        else:
            yp = self._head_transformed(h, "p")
        return sx_b, self.yj_p.inverse_transform(yp)

    def gate_probability(self, X: Any) -> np.ndarray:
        """P_P(u), shape (N,), for X (N, 3) [speed m/s, sx_min m, sx_max m]."""
        return self.gate.probability_of(validate_inputs(X))

    def plan_details(self, X: Any) -> PlanDetails:
        XT = validated_columns(X)
        X = XT.T
        raw_b, raw_p, logit = self._net.evaluate(XT)
        assert raw_p is not None and logit is not None  # the network has a P head and a gate
        with np.errstate(invalid="ignore"):  # rows that overflow are recomputed below
            d = self._details(X, raw_b, raw_p, logit)
        return self._with_reference_rows(d, X, ~(np.isfinite(raw_b) & np.isfinite(raw_p)))

    def _reference_details(self, X: np.ndarray) -> PlanDetails:
        """:meth:`plan_details` on the float64 reference path, for validated X (N, 3)."""
        raw_b, raw_p = self.head_predictions(X)
        return self._details(X, raw_b, raw_p, self.gate.logit_of(X))

    def _details(
        self, X: np.ndarray, raw_b: np.ndarray, raw_p: np.ndarray, logit: np.ndarray
    ) -> PlanDetails:
        use_p = chooses_p(logit, logit_threshold(self.tau))
        raw = np.where(use_p, raw_p, raw_b)
        sx, clamped = _clamp(raw, X)
        prob = self.gate.probability_from_logit(logit)
        return PlanDetails(sx, raw, clamped, np.where(use_p, "P", "B"), prob)

    def artifact_fields(self) -> dict[str, Any]:
        return {
            "input_scaler": self.input_scaler.to_dict(),
            "yj_b": self.yj_b.to_dict(),
            "yj_p": None if self.yj_p is None else self.yj_p.to_dict(),
            "p_head": {
                "kind": self.p_head,
                "law": None if self.law is None else self.law.to_dict(),
            },
            "gate": self.gate.to_dict(),
            "tau": self.tau,
        }

    @classmethod
    def from_artifact(cls, a: ArtifactContents) -> GatedPlanner:
        f = a.fields
        # Format 1 recorded neither the P head's kind (linear or hidden, read from the
        # tensors) nor the gate's features (always u = [V_s, width]).
        head = f.get("p_head") or {}
        law = head.get("law")
        return cls(
            RobustScaler.from_dict(f["input_scaler"]),
            YeoJohnson.from_dict(f["yj_b"]),
            None if f.get("yj_p") is None else YeoJohnson.from_dict(f["yj_p"]),
            a.tensors,
            LogisticGate.from_dict(f["gate"]),
            json_number("tau", f["tau"]),
            a.metadata,
            head.get("kind", ""),
            None if law is None else SpeedLaw.from_dict(law),
        )

    def baseline_planner(self) -> SingleHeadPlanner:
        """The stage-1 network alone (backbone and B head), as a single-head planner."""
        weights = {k: v for k, v in self.weights.items() if not k.startswith("head_p.")}
        meta = {"name": f"{self.name} (B head)", "base": self.name}
        return SingleHeadPlanner(self.input_scaler, self.yj_b, weights, meta)


_KINDS: dict[str, type[SingleHeadPlanner] | type[GatedPlanner]] = {
    "single": SingleHeadPlanner,
    "gated": GatedPlanner,
}


def load_planner(path: str | os.PathLike[str]) -> GatedPlanner | SingleHeadPlanner:
    """Read the planner artifact at ``path`` (a directory written by ``planner.save``, or its
    ``planner.json``); every check of :func:`read_planner_artifact` applies, and a kind, field
    or tensor that does not fit is a ``ValueError`` naming the file."""
    contents = read_planner_artifact(path)
    meta_path = contents.path / META_FILE
    cls = _KINDS.get(contents.kind) if isinstance(contents.kind, str) else None
    if cls is None:
        raise ValueError(f"{meta_path}: unknown planner kind {contents.kind!r}")
    with reading_artifact(meta_path):
        return cls.from_artifact(contents)
