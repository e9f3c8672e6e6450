"""The planners' plan-time path, prepared once per planner so that a call does no avoidable work.

:class:`GatedPlanner` and :class:`SingleHeadPlanner` (:mod:`planner.inference.planners`) plan
through a :class:`CompiledNetwork` built with the planner. What it prepares once:

- the robust scaler of eq. (13) folded into the first layer,
  W₁ x̃ + b₁ = (W₁ / s) x + (b₁ − (W₁ / s) c), and likewise into the x̃ columns of a residual
  P head, so raw SI inputs go straight into the first matrix product;
- every weight matrix transposed and contiguous with the bias as an extra row (each block carries
  a column of ones, so a layer is one matrix product and one ReLU, no separate bias pass); for
  batches the two wide backbone layers in :data:`BATCH_DTYPE` (float32) and the last backbone
  layer and the heads in float64, for single scenarios everything in float64. The float64 end
  matters: a P domain's Yeo–Johnson transform can have a scale of ~10⁴, so near short S_x a
  float32 rounding of h_K moved S_x by up to 1.02 mm (100,000 off-grid inputs, seed 7), against
  0.30 mm with the last layer in float64. A linear P head is stacked with the B head into one
  matrix;
- the gate's standardisation folded into its coefficients (float64: it chooses the head, and a
  flipped choice would move S_x by metres); for the paper's u = [V_s, width] (eq. 20) the logit
  is then a linear function of X.

Per call:

- batches run in blocks of :data:`BLOCK_ROWS` rows, which stay in cache, with BLAS limited to
  one thread for the call (threadpoolctl, imported on the first batch larger than a block; the
  limit is process-wide while the call runs and shared by concurrent calls): a
  product this small gains nothing from a second thread, and when another process keeps the
  other core busy two BLAS threads fight over it (measured here: plan_batch 3–4× slower). The
  element-wise steps (Yeo–Johnson inverse, gate, clamp) run in float64 over the whole batch.
  The heads of the last linear layer (B, or B and a linear P) take the inverse in log form
  (:func:`planner.inference.scaling.log1p_inverse`): log(1 + S_x) of both, the gate's choice
  row by row, then one ``exp`` per scenario (plan_batch on 10,000 scenarios: 3.43 → 3.08 ms
  here, interleaved in one process, against boolean-indexed ``power`` passes).
- a single scenario (``plan``) takes a float64 path on 1-D arrays with the gate and the
  Yeo–Johnson inverse in plain floats, after scalar validation.

Outputs equal the float64 reference path (``features`` / ``head_predictions``, which mirror the
torch network) to well under 1e-3 m (a test checks 100,000 off-grid inputs for every shipped
planner).
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.inference.gate import sigmoid
from planner.inference.scaling import log1p_inverse

__all__ = ["BATCH_DTYPE", "BLOCK_ROWS", "CompiledNetwork", "compile_planner", "validated_columns"]

BATCH_DTYPE = np.float32
"""Dtype of the batched matrix products (float32: within 1e-3 m of float64, and faster)."""

BLOCK_ROWS = 384
"""Scenarios per block of a batch (measured fastest on the 2-core build machine, with and without
a busy second core; docs/performance.md)."""


def validated_columns(X: Any) -> np.ndarray:
    """Planner inputs X (N, 3) or (3,) [V_s m/s, S_x,min m, S_x,max m] as contiguous float64
    rows (3, N) [V; lo; hi], the layout every plan-time step reads.

    The common, valid case is checked on the rows in a few passes (min and max of each row: a
    NaN or ±inf fails them); anything else goes to
    :func:`planner.inference.planners.validate_inputs`, which words the error (or accepts)."""
    arr = X if isinstance(X, np.ndarray) and X.dtype.kind == "f" else None
    if arr is not None and arr.ndim == 2 and arr.shape[1] == 3 and arr.shape[0] > 0:
        XT = np.ascontiguousarray(arr.T, dtype=np.float64)
        low = XT.min(axis=1)
        if low[0] > 0.0 and low[1] > 0.0 and XT.max() < math.inf and (XT[1] < XT[2]).all():
            return XT
    from planner.inference.planners import validate_inputs

    return np.ascontiguousarray(validate_inputs(X).T)


def _sigmoid_one(logit: float) -> float:
    e = math.exp(-abs(logit))
    return 1.0 / (1.0 + e) if logit >= 0 else e / (1.0 + e)


def _fold_scaler(W: np.ndarray, b: np.ndarray, center: np.ndarray, scale: np.ndarray):
    """(W', b') with W' x + b' = W (x − center) / scale + b, in float64."""
    Wf = W / scale[None, :]
    return Wf, b - Wf @ center


def _augmented(W: np.ndarray, b: np.ndarray) -> np.ndarray:
    """[W | b], shape (out, in + 1): a layer applied to columns that end in a 1."""
    return np.hstack([W, b[:, None]])


@dataclass(frozen=True, eq=False)
class _Layers:
    """A chain of linear layers (ReLU after each but the last): ``batch`` holds the augmented
    matrices [W | b] (:func:`_augmented`) in :data:`BATCH_DTYPE` (the last one in float64 when
    asked), ``single`` float64 (Wᵀ, b) pairs."""

    batch: tuple[np.ndarray, ...]
    single: tuple[tuple[np.ndarray, np.ndarray], ...]

    @classmethod
    def of(cls, layers: list[tuple[np.ndarray, np.ndarray]], float64_last: bool = False) -> _Layers:
        single = tuple((np.ascontiguousarray(W.T), b.copy()) for W, b in layers)
        batch = [_augmented(W, b).astype(BATCH_DTYPE) for W, b in layers]
        if float64_last:
            batch[-1] = _augmented(*layers[-1])
        return cls(tuple(batch), single)


def _run_single(layers, h: np.ndarray, relu_last: bool) -> np.ndarray:
    last = len(layers) - 1
    for i, (W, b) in enumerate(layers):
        h = h @ W
        h += b
        if relu_last or i < last:
            np.maximum(h, 0.0, out=h)
    return h


def _run_columns(mats: tuple[np.ndarray, ...], h: np.ndarray, bufs: list[tuple]) -> np.ndarray:
    """ReLU layers on a block ``h`` (in + 1, m) of columns whose last row is 1.

    Activations are kept features × rows so that each layer's output, written into a buffer
    whose last row is 1, is one contiguous slab (rows × features would need a strided write, 3×
    slower here). The ReLU takes an array of zeros, not the scalar 0: numpy's ``maximum`` against
    a broadcast scalar runs about 4× slower per element (measured, numpy 2.4). ``bufs`` holds, per
    layer, (output view, zeros, next input view) for full blocks; a shorter block slices them."""
    m = h.shape[1]
    for M, (out, zeros, nxt) in zip(mats, bufs):
        if m == out.shape[1]:
            np.maximum(M @ h, zeros, out=out)
            h = nxt
        else:
            np.maximum(M @ h, zeros[:, :m], out=out[:, :m])
            h = nxt[:, :m]
    return h


def _buffers(
    mats: tuple[np.ndarray, ...], columns: int, input_dtype: Any
) -> list[tuple[np.ndarray, ...]]:
    """Per layer of :func:`_run_columns` on inputs of ``input_dtype``: a buffer of ones
    (width + 1, columns) seen as the output rows (width, columns) and as the next layer's input
    (width + 1, columns), and the zeros (width, columns) of the ReLU.

    A buffer has the dtype of the layer that reads it (float64 after the last), so that a float32
    product feeding a float64 layer is widened as the ReLU writes it, not inside the next matrix
    product (measured: 9 % faster per block than a float32 buffer); the zeros have the product's
    dtype, so the ReLU reads no mixed inputs."""
    out = []
    dtype = np.dtype(input_dtype)
    for i, M in enumerate(mats):
        width = M.shape[0]
        product = np.result_type(M.dtype, dtype)
        dtype = mats[i + 1].dtype if i + 1 < len(mats) else np.dtype(np.float64)
        buf = np.ones((width + 1, columns), dtype=dtype)
        out.append((buf[:width], np.zeros((width, columns), product), buf))
    return out


LIMIT_BLAS_THREADS = True
"""Hold BLAS to one thread while a batch larger than a block is planned (module notes). The
performance harness turns it off to measure 1 and 2 BLAS threads."""

_BLAS = None  # threadpoolctl's controller of the loaded BLAS, made on first use (False: none)
_LIMIT_LOCK = threading.Lock()
_LIMIT_USERS = 0  # threads inside _one_blas_thread; the first sets the limit, the last restores
_LIMITER = None


@contextlib.contextmanager
def _one_blas_thread(active: bool) -> Iterator[None]:
    """BLAS limited to one thread inside the block when ``active`` (and threadpoolctl is there).

    The limit is process-wide (threadpoolctl sets the BLAS library's own thread count), so other
    threads' BLAS calls also run on one thread meanwhile. Concurrent callers share one limit: the
    first to enter sets it and the last to leave restores the original count."""
    global _BLAS, _LIMIT_USERS, _LIMITER
    active = active and LIMIT_BLAS_THREADS
    if active and _BLAS is None:
        try:
            from threadpoolctl import ThreadpoolController

            _BLAS = ThreadpoolController().select(user_api="blas") or False
        except Exception:  # threadpoolctl missing or unable to inspect this process: no limit
            _BLAS = False
    if not active or not _BLAS:
        yield
        return
    with _LIMIT_LOCK:
        if _LIMIT_USERS == 0:
            _LIMITER = _BLAS.limit(limits=1)
        _LIMIT_USERS += 1
    try:
        yield
    finally:
        with _LIMIT_LOCK:
            _LIMIT_USERS -= 1
            if _LIMIT_USERS == 0:
                _LIMITER.restore_original_limits()
                _LIMITER = None


@dataclass(frozen=True, eq=False)
class CompiledNetwork:
    """The prepared plan-time evaluation of one planner (module notes). Built by
    :func:`compile_planner`; inputs are validated float64 X of shape (N, 3) [V_s m/s,
    S_x,min m, S_x,max m] or three floats."""

    backbone: _Layers  # the last layer in float64 (module notes)
    heads: _Layers  # the last linear layer on h_K: B, or [B | linear P]; float64
    p_kind: str  # "", "linear", "hidden", "residual" or "physics"
    p_layers: _Layers | None  # hidden P head (on h_K), or residual P head after its first layer
    p_first: np.ndarray | None  # residual: first layer on [h_K, 1, V, lo, hi] (folded)
    p_first_single: tuple[np.ndarray, np.ndarray] | None  # the same as (Wᵀ, b) in float64
    yj_b: Any  # the planner's YeoJohnson transforms (planner.inference.scaling)
    yj_p: Any
    yj_log: np.ndarray | None  # (5, k) log1p_coefficients of the k rows of z (None: a λ = 0)
    law: Any
    gate_kind: str  # "", "speed_width", "quadratic" or "constant"
    gate_coef: np.ndarray | None  # folded coefficients of the gate's logit
    gate_intercept: float
    gate_constant: float | None
    tau: float
    # Per thread: the buffers of full blocks, made once (_block_buffers).
    _scratch: threading.local = field(default_factory=threading.local, repr=False)

    # ------------------------------------------------------------------ batches
    def evaluate(self, XT: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """``(sx_B, sx_P, P_P)`` before clamping, each (N,) float64, for validated inputs as
        contiguous rows XT (3, N) [V; lo; hi] (:func:`validated_columns`); sx_P and P_P are None
        for a single-head planner."""
        z, zp = self._forward(XT)
        sx_b = self.yj_b.inverse_transform(z[0])
        if not self.p_kind:
            return sx_b, None, None
        return sx_b, self._p_output(z, zp, sx_b, XT), self._gate(XT)

    def plan_batch(self, XT: np.ndarray) -> np.ndarray:
        """S_x (m), (N,), before the caller's finiteness check and clamped into the range, for
        validated XT (3, N). The gate's choice is "logit > ln(τ / (1 − τ))", the same as
        P_P > τ without the sigmoid. The heads in z (B, and a linear P) take the log-form
        inverse (module notes), so a B row equals the base planner's S_x bit for bit whatever
        the P head's kind; with λ = 0 (no log form) each row takes one masked ``power`` pass."""
        z, zp = self._forward(XT)
        lo, hi = XT[1], XT[2]
        if self.yj_log is not None:
            linear = self.p_kind == "linear"
            use_p = self._uses_p(XT) if self.p_kind else None
            t = log1p_inverse(z, self.yj_log)  # z is overwritten: a linear P head is read here
            t = np.where(use_p, t[1], t[0]) if linear else t[0]
            np.exp(t, out=t)
            t -= 1.0  # S_x of the chosen linear head, or of B (negative S_x floored at 0)
            if self.p_kind and not linear:
                t = np.where(use_p, self._p_output(None, zp, t, XT), t)
            return np.clip(t, lo, hi, out=t)
        if not self.p_kind:
            return np.clip(self.yj_b.inverse_transform(z[0]), lo, hi)
        use_p = self._uses_p(XT)
        if self.p_kind == "linear":  # one Yeo–Johnson inverse per row, not two
            raw = np.empty(len(use_p))
            raw[use_p] = self.yj_p.inverse_transform(z[1][use_p])
            raw[~use_p] = self.yj_b.inverse_transform(z[0][~use_p])
        else:
            sx_b = self.yj_b.inverse_transform(z[0])
            raw = np.where(use_p, self._p_output(z, zp, sx_b, XT), sx_b)
        return np.clip(raw, lo, hi)

    def _forward(self, XT: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """The last linear layer's outputs z (k, N) float64 (B, or B and a linear P), and a
        hidden or residual P head's network output (N,) (else None), from XT (3, N)."""
        n = XT.shape[1]
        # Inputs beyond float32's range overflow here; the caller then falls back to float64.
        with _one_blas_thread(n > BLOCK_ROWS), np.errstate(over="ignore", invalid="ignore"):
            block = max(1, min(n, BLOCK_ROWS))  # an empty batch still gets 1-column buffers
            bufs = self._block_buffers("backbone", self.backbone.batch, block, BATCH_DTYPE)
            width = self.backbone.batch[-1].shape[0]  # h_K's width
            xa = np.ones((4, n), dtype=BATCH_DTYPE)
            xa[:3] = XT
            head = self.heads.batch[0]  # float64 (k, width + 1)
            z = np.empty((head.shape[0], n))
            h_all = None
            if self.p_kind in ("hidden", "residual"):
                rows = width + (4 if self.p_kind == "residual" else 1)
                h_all = np.empty((rows, n))  # float64, as h_K is
                if self.p_kind == "residual":
                    h_all[width + 1 :] = xa[:3]
            for s in range(0, n, block):
                e = min(n, s + block)
                h = _run_columns(self.backbone.batch, xa[:, s:e], bufs)  # [h_K; 1], float64
                z[:, s:e] = head @ h
                if h_all is not None:
                    h_all[: width + 1, s:e] = h
            zp = None if h_all is None else self._p_network(h_all, n, block)
        return z, zp

    def _block_buffers(self, key: str, mats: tuple, block: int, dtype: Any) -> list[tuple]:
        """:func:`_buffers` for ``mats``, kept per thread for full blocks (making them took about
        0.15 ms of a 10,000-row call); a batch shorter than a block gets its own. Reuse is safe:
        a layer writes only its output rows, never the row of ones."""
        if block != BLOCK_ROWS:
            return _buffers(mats, block, dtype)
        kept = self._scratch.__dict__
        bufs = kept.get(key)
        if bufs is None or bufs[0][0].shape[1] != block:  # BLOCK_ROWS was changed meanwhile
            bufs = kept[key] = _buffers(mats, block, dtype)
        return bufs

    def _p_output(self, z, zp_net, sx_b: np.ndarray, XT: np.ndarray) -> np.ndarray:
        """The P head's S_x (m) before clamping, (N,)."""
        if self.p_kind == "linear":
            return self.yj_p.inverse_transform(z[1])
        if self.p_kind == "physics":
            return self.law.sx(XT[0])
        zp = zp_net
        if self.p_kind == "residual":
            zp = self.yj_p.transform(np.clip(sx_b, XT[1], XT[2])) + zp
        return self.yj_p.inverse_transform(zp)

    def _p_network(self, h_all: np.ndarray, n: int, block: int) -> np.ndarray:
        """The hidden or residual P head's network output (N,) float64 from the stored columns
        ([h_K; 1], or [h_K; 1; V; lo; hi] for a residual head)."""
        mats = self.p_layers.batch
        relu = (*([self.p_first] if self.p_first is not None else []), *mats[:-1])
        bufs = self._block_buffers("p", relu, block, h_all.dtype)
        out = np.empty(n)
        for s in range(0, n, block):
            e = min(n, s + block)
            h = _run_columns(relu, h_all[:, s:e], bufs)
            out[s:e] = (mats[-1] @ h)[0]
        return out

    def _logit(self, XT: np.ndarray) -> np.ndarray:
        """The gate's logit (N,) from XT (3, N) [V; lo; hi] (float64)."""
        if self.gate_kind == "speed_width":
            return self.gate_coef @ XT + self.gate_intercept
        with np.errstate(over="ignore", invalid="ignore"):
            logit = _quadratic_logit(self.gate_coef, self.gate_intercept, *XT)
        if not np.isfinite(logit).all():
            from planner.inference.gate import gate_features

            gate_features(XT.T, "quadratic")  # raises the named error for inputs too large
        return logit

    def _uses_p(self, XT: np.ndarray) -> np.ndarray:
        """P_P > τ for each column of XT; for 0 < τ < 1 as logit > ln(τ / (1 − τ))."""
        if self.gate_kind == "constant" or not 0.0 < self.tau < 1.0:
            return self._gate(XT) > self.tau
        return self._logit(XT) > math.log(self.tau / (1.0 - self.tau))

    def _gate(self, XT: np.ndarray) -> np.ndarray:
        """P_P (N,) from XT (3, N)."""
        if self.gate_kind == "constant":
            return np.full(XT.shape[1], self.gate_constant)
        return sigmoid(self._logit(XT))

    # ---------------------------------------------------------------- one input
    def plan_one(self, v: float, lo: float, hi: float) -> float:
        """S_x (m) for one validated scenario, clamped into [lo, hi]."""
        x = np.array((v, lo, hi))
        h = _run_single(self.backbone.single, x, True)
        z = _run_single(self.heads.single, h, False)
        use_p = False
        if self.p_kind:
            use_p = self._gate_one(v, lo, hi) > self.tau
        if not use_p:
            raw = self.yj_b.inverse_one(float(z[0]))
        elif self.p_kind == "linear":
            raw = self.yj_p.inverse_one(float(z[1]))
        elif self.p_kind == "physics":
            raw = float(self.law.sx(np.array([v]))[0])
        else:
            W1, b1 = self.p_first_single if self.p_first_single else self.p_layers.single[0]
            rest = self.p_layers.single if self.p_first_single else self.p_layers.single[1:]
            inp = np.concatenate([h, x]) if self.p_first_single else h
            r = inp @ W1
            r += b1
            np.maximum(r, 0.0, out=r)
            zp = float(_run_single(rest, r, False)[0])
            if self.p_kind == "residual":
                sx_b = min(max(self.yj_b.inverse_one(float(z[0])), lo), hi)
                zp += float(self.yj_p.transform(np.array([sx_b]))[0])
            raw = self.yj_p.inverse_one(zp)
        return min(max(raw, lo), hi)

    def _gate_one(self, v: float, lo: float, hi: float) -> float:
        if self.gate_kind == "constant":
            return float(self.gate_constant)
        c = self.gate_coef
        if self.gate_kind == "speed_width":
            logit = v * c[0] + lo * c[1] + hi * c[2] + self.gate_intercept
        else:
            logit = _quadratic_logit(c, self.gate_intercept, v, lo, hi)
        return _sigmoid_one(float(logit))


def _quadratic_logit(c: np.ndarray, intercept: float, v: Any, lo: Any, hi: Any) -> Any:
    """A quadratic gate's logit from folded coefficients ``c`` (9,) for the features
    [V, lo, hi, V², V·lo, V·hi, lo², lo·hi, hi²] (:func:`gate_features`); floats or arrays."""
    return (
        v * c[0] + lo * c[1] + hi * c[2]
        + v * v * c[3] + v * lo * c[4] + v * hi * c[5]
        + lo * lo * c[6] + lo * hi * c[7] + hi * hi * c[8]
        + intercept
    )  # fmt: skip


def _gate_parts(gate: Any) -> tuple[str, np.ndarray | None, float, float | None]:
    """(kind, folded coefficients, intercept, constant) of a :class:`LogisticGate`: the logit
    coef · (u − mean) / scale + intercept written directly in X's columns or products."""
    if gate.constant_ is not None:
        return "constant", None, 0.0, float(gate.constant_)
    w = gate.coef_ / gate.scale_
    intercept = float(gate.intercept_ - w @ gate.mean_)
    if gate.features == "speed_width":  # u = [V, hi − lo]
        return "speed_width", np.array([w[0], -w[1], w[1]]), intercept, None
    return "quadratic", w.copy(), intercept, None


def compile_planner(planner: Any) -> CompiledNetwork:
    """The :class:`CompiledNetwork` of a :class:`GatedPlanner` or :class:`SingleHeadPlanner`;
    a ``ValueError`` if its prepared arrays overflow (:func:`_check_finite`)."""
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is checked for, and refused
        net = _compile(planner)
    _check_finite(net)
    return net


def _compile(planner: Any) -> CompiledNetwork:
    center, scale = planner.input_scaler.center_, planner.input_scaler.scale_
    backbone = list(planner._backbone)
    backbone[0] = _fold_scaler(*backbone[0], center, scale)
    head_b = planner._heads["b"]
    p_kind = getattr(planner, "p_head", "")
    p_layers = p_first = p_first_single = None
    heads = head_b
    if p_kind == "linear":
        (Wb, bb), (Wp, bp) = head_b[0], planner._heads["p"][0]
        heads = [(np.vstack([Wb, Wp]), np.concatenate([bb, bp]))]
    elif p_kind == "hidden":
        p_layers = _Layers.of(planner._heads["p"], float64_last=True)
    elif p_kind == "residual":
        layers = list(planner._heads["p"])
        W1, b1 = layers[0]
        width = W1.shape[1] - 3
        Wx, b1f = _fold_scaler(W1[:, width:], b1, center, scale)
        # Columns for [h_K; 1; V; lo; hi]: the h weights, the (folded) bias, the folded x weights.
        p_first = np.hstack([W1[:, :width], b1f[:, None], Wx]).astype(BATCH_DTYPE)
        p_first_single = (np.ascontiguousarray(np.hstack([W1[:, :width], Wx]).T), b1f)
        p_layers = _Layers.of(layers[1:], float64_last=True)
    yj_b = getattr(planner, "yj_b", None) or planner.target
    yj_p = getattr(planner, "yj_p", None)
    parts = [t.log1p_coefficients() for t in ((yj_b, yj_p) if p_kind == "linear" else (yj_b,))]
    yj_log = None if None in parts else np.array(parts).T.copy()  # one column per row of z
    gate_kind, coef, intercept, constant = ("", None, 0.0, None)
    if p_kind:
        gate_kind, coef, intercept, constant = _gate_parts(planner.gate)
    net = CompiledNetwork(
        backbone=_Layers.of(backbone, float64_last=True),
        heads=_Layers.of(heads, float64_last=True),
        p_kind=p_kind,
        p_layers=p_layers,
        p_first=p_first,
        p_first_single=p_first_single,
        yj_b=yj_b,
        yj_p=yj_p,
        yj_log=yj_log,
        law=getattr(planner, "law", None),
        gate_kind=gate_kind,
        gate_coef=coef,
        gate_intercept=intercept,
        gate_constant=constant,
        tau=float(getattr(planner, "tau", 1.0)),
    )
    return net


def _check_finite(net: CompiledNetwork) -> None:
    """Refuse a planner whose prepared arrays overflow: weights divided by a tiny input scale
    (say 1e-308) would make every plan NaN rather than fail where the cause is visible."""
    arrays = [
        *net.backbone.batch,
        *net.heads.batch,
        *(a for pair in net.backbone.single for a in pair),
    ]
    if net.p_layers is not None:
        arrays += [*net.p_layers.batch, *(a for pair in net.p_layers.single for a in pair)]
    arrays += [a for a in (net.p_first, net.gate_coef) if a is not None]  # (yj_log holds ∞)
    if not all(np.isfinite(a).all() for a in arrays) or not math.isfinite(net.gate_intercept):
        raise ValueError(
            "the planner's weights, input scaler and gate overflow when combined (an input_scaler "
            "or gate scale too small for its weights?): its plans would be NaN"
        )
