"""The planners' plan-time path, prepared once per planner so that a call does no avoidable work.

:class:`GatedPlanner` and :class:`SingleHeadPlanner` (:mod:`planner.inference.planners`) plan
through a :class:`CompiledNetwork` built with the planner. What it prepares once:

- the robust scaler of eq. (13) folded into the first layer,
  W₁ x̃ + b₁ = (W₁ / s) x + (b₁ − (W₁ / s) c), and likewise into the x̃ columns of a residual
  P head, so raw SI inputs go straight into the first matrix product;
- every weight matrix with the bias as an extra column, in float64 (each block carries a row of
  ones, so a layer is one matrix product and one ReLU, no separate bias pass), and a linear P
  head stacked with the B head into one matrix;
- the gate's standardisation folded into its coefficients; for the paper's u = [V_s, width]
  (eq. 20) the logit is then a linear function of X.

A row's answer depends on that row alone. ``plan_batch(X)[i]`` is the same bits whatever the
other rows, the batch size, the chunk and block sizes and the BLAS thread count, because every
step computes each scenario's values by the same operations:

- every matrix product is float64 GEMM with at least two rows and a multiple of
  :data:`COLUMN_GROUP` columns. OpenBLAS's float32 kernels round a column differently by where
  it sits in a block (the Haswell kernels' tail tiles: 340 of 400 row × batch-size cases on an
  AMD EPYC), and a one-column or one-row product takes the matrix-vector path, whose sums are
  ordered differently. Its float64 GEMM kernels accumulate every element the same way wherever
  it sits as long as the column count is a multiple of a small group: 2 for the Haswell, Zen,
  Sandybridge and Nehalem kernels, 8 for the SkylakeX (AVX-512) ones, whose narrower tail tiles
  for 1, 2 or 4 leftover columns sum in another order (measured on an Intel Xeon: up to 54,693
  of the cases tried differed without the grouping, none with it). So a one-row head is padded
  with a zero row and a batch with columns of ones, and blocks hold whole groups;
  ``tests/test_plan_rows.py`` checks the Haswell and Sandybridge kernels on any x86-64 CPU and
  the SkylakeX ones where the CPU has AVX-512;
- the gate's logit is written out element-wise (no matrix-vector product) in the same order as
  the one-scenario path, and the head is chosen on it by :func:`planner.inference.gate.chooses_p`;
- the rest (Yeo–Johnson inverse, clamp) is element-wise numpy, exact per element.

Float64 also keeps the plans within 1e-9 m of the reference path (``features`` /
``head_predictions``, which mirror the torch network). Float32 products were faster but neither
row-independent nor as accurate (1e-4 m; docs/performance.md has the measured cost).

Per call:

- batches run in blocks of :data:`BLOCK_ROWS` rows, which stay in cache, with BLAS limited to
  one thread for the call (threadpoolctl, imported on the first batch larger than a block; the
  limit is process-wide while the call runs and shared by concurrent calls): a product this small
  gains nothing from a second thread, and when another process keeps the other core busy two
  BLAS threads fight over it. The results do not depend on the limit (the module notes above).
  The element-wise steps (Yeo–Johnson inverse, gate, clamp) run over the whole batch.
  The heads of the last linear layer (B, or B and a linear P) take the inverse in log form
  (:func:`planner.inference.scaling.log1p_inverse`): log(1 + S_x) of both, the gate's choice
  row by row, then one ``exp`` per scenario.
- a single scenario (``plan``) takes a float64 path on 1-D arrays with the gate and the
  Yeo–Johnson inverse in plain floats, after scalar validation. It chooses the head on the same
  logit as a batch does; its S_x agrees with ``plan_batch`` to float64 round-off.
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.inference.gate import chooses_p, gate_features, logit_threshold
from planner.inference.scaling import log1p_inverse

__all__ = ["BATCH_DTYPE", "BLOCK_ROWS", "COLUMN_GROUP", "CompiledNetwork", "compile_planner"]

BATCH_DTYPE = np.float64
"""Dtype of the batched matrix products (module notes: float64 GEMM is row-independent)."""

BLOCK_ROWS = 384
"""Scenarios per block of a batch (measured fastest on the 2-core build machine, with and without
a busy second core; docs/performance.md). Rounded up to a multiple of :data:`COLUMN_GROUP`."""

COLUMN_GROUP = 16
"""Every matrix product of a batch has a multiple of this many columns (module notes): a batch is
padded to it with columns of ones. 8 was enough with OpenBLAS's SkylakeX kernels and 2 with its
Haswell, Sandybridge and Nehalem ones (every shipped planner's matrices, 1 to 400 columns, block
starts shifted 0 to 16); 16 leaves a margin for kernels not measured."""


def _fold_scaler(
    W: np.ndarray, b: np.ndarray, center: np.ndarray, scale: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(W', b') with W' x + b' = W (x − center) / scale + b, in float64."""
    Wf = W / scale[None, :]
    return Wf, b - Wf @ center


def _augmented(W: np.ndarray, b: np.ndarray) -> np.ndarray:
    """[W | b], shape (max(out, 2), in + 1): a layer applied to columns that end in a 1. A
    one-row layer gets a zero second row, so that its product is GEMM, not matrix-vector."""
    M = np.hstack([W, b[:, None]])
    if M.shape[0] == 1:
        M = np.vstack([M, np.zeros_like(M)])
    return np.ascontiguousarray(M, dtype=np.float64)


def _round_up(n: int, group: int) -> int:
    """The least multiple of ``group`` that is >= max(n, 1)."""
    return max(group, -(-n // group) * group)


@dataclass(frozen=True, eq=False)
class _Layers:
    """A chain of linear layers (ReLU after each but the last): ``batch`` holds the augmented
    float64 matrices [W | b] (:func:`_augmented`), ``single`` float64 (Wᵀ, b) pairs."""

    batch: tuple[np.ndarray, ...]
    single: tuple[tuple[np.ndarray, np.ndarray], ...]

    @classmethod
    def of(cls, layers: list[tuple[np.ndarray, np.ndarray]]) -> _Layers:
        single = tuple((np.ascontiguousarray(W.T), b.copy()) for W, b in layers)
        return cls(tuple(_augmented(W, b) for W, b in layers), single)


def _run_single(
    layers: Sequence[tuple[np.ndarray, np.ndarray]], h: np.ndarray, relu_last: bool
) -> np.ndarray:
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
        if m != out.shape[1]:
            out, zeros, nxt = out[:, :m], zeros[:, :m], nxt[:, :m]
        np.matmul(M, h, out=out)  # straight into the buffer: no temporary per layer
        np.maximum(out, zeros, out=out)
        h = nxt
    return h


def _buffers(mats: tuple[np.ndarray, ...], columns: int) -> list[tuple[np.ndarray, ...]]:
    """Per layer of :func:`_run_columns`: a float64 buffer of ones (width + 1, columns) seen as
    the output rows (width, columns) and as the next layer's input (width + 1, columns), and the
    zeros (width, columns) of the ReLU."""
    out: list[tuple[np.ndarray, ...]] = []
    for M in mats:
        width = M.shape[0]
        buf = np.ones((width + 1, columns))
        out.append((buf[:width], np.zeros((width, columns)), buf))
    return out


LIMIT_BLAS_THREADS = True
"""Hold BLAS to one thread while a batch larger than a block is planned (module notes). The
performance harness turns it off to measure 1 and 2 BLAS threads."""

# threadpoolctl's controller of the loaded BLAS, made on first use (False: none); threadpoolctl
# has no type hints, hence Any, as for the limiter it returns.
_BLAS: Any = None
_LIMIT_LOCK = threading.Lock()
_LIMIT_USERS = 0  # threads inside _one_blas_thread; the first sets the limit, the last restores
_LIMITER: Any = None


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

    backbone: _Layers
    heads: _Layers  # the last linear layer on h_K: B, or [B | linear P]
    p_kind: str  # "", "linear", "hidden", "residual" or "physics"
    p_layers: _Layers | None  # hidden P head (on h_K), or residual P head after its first layer
    p_first: np.ndarray | None  # residual: first layer on [h_K, 1, V, lo, hi] (folded)
    p_first_single: tuple[np.ndarray, np.ndarray] | None  # the same as (Wᵀ, b)
    yj_b: Any  # the planner's YeoJohnson transforms (planner.inference.scaling)
    yj_p: Any
    yj_log: np.ndarray | None  # (5, k) log1p_coefficients of the k rows of z (None: a λ = 0)
    law: Any
    gate_kind: str  # "", "speed_width", "quadratic" or "constant"
    gate_coef: np.ndarray | None  # folded coefficients of the gate's logit
    gate_intercept: float  # (a constant gate: its constant's logit)
    threshold: float  # the logit above which the P head plans (gate.logit_threshold(τ))
    # Per thread: the buffers of full blocks, made once (_block_buffers).
    _scratch: threading.local = field(default_factory=threading.local, repr=False)

    # ------------------------------------------------------------------ batches
    def evaluate(self, XT: np.ndarray) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
        """``(sx_B, sx_P, logit)`` before clamping, each (N,) float64, for validated inputs as
        contiguous rows XT (3, N) [V; lo; hi] (:func:`planner.inference.inputs.validated_columns`);
        sx_P and the gate's logit are None for a single-head planner."""
        z, zp = self._forward(XT)
        sx_b = self.yj_b.inverse_transform(z[0])
        if not self.p_kind:
            return sx_b, None, None
        return sx_b, self._p_output(z, zp, sx_b, XT), self._logit(XT)

    def plan_batch(self, XT: np.ndarray) -> np.ndarray:
        """S_x (m), (N,), before the caller's finiteness check and clamped into the range, for
        validated XT (3, N). The heads in z (B, and a linear P) take the log-form inverse
        (module notes), so a B row equals the base planner's S_x bit for bit whatever the P
        head's kind; with λ = 0 (no log form) each row takes one masked ``power`` pass."""
        z, zp = self._forward(XT)
        lo, hi = XT[1], XT[2]
        # None (a single-head planner) exactly when p_kind is "".
        use_p = chooses_p(self._logit(XT), self.threshold) if self.p_kind else None
        if self.yj_log is not None:
            linear = self.p_kind == "linear"
            t = log1p_inverse(z, self.yj_log)  # z is overwritten: a linear P head is read here
            t = np.where(use_p, t[1], t[0]) if use_p is not None and linear else t[0]
            np.exp(t, out=t)
            t -= 1.0  # S_x of the chosen linear head, or of B (negative S_x floored at 0)
            if use_p is not None and not linear:
                t = np.where(use_p, self._p_output(None, zp, t, XT), t)
            return np.clip(t, lo, hi, out=t)
        if use_p is None:
            return np.clip(self.yj_b.inverse_transform(z[0]), lo, hi)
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
        hidden or residual P head's network output (N,) (else None), from XT (3, N).

        The batch is padded with columns of ones to a multiple of :data:`COLUMN_GROUP` and cut
        into blocks of whole groups, so that every product has a column count the kernels
        treat alike (module notes); the padding's outputs are dropped."""
        n = XT.shape[1]
        cols = _round_up(n, COLUMN_GROUP)
        # Inputs near float64's range overflow here; the caller then takes the reference path.
        with _one_blas_thread(n > BLOCK_ROWS), np.errstate(over="ignore", invalid="ignore"):
            block = min(cols, _round_up(BLOCK_ROWS, COLUMN_GROUP))
            bufs = self._block_buffers("backbone", self.backbone.batch, block)
            width = self.backbone.batch[-1].shape[0]  # h_K's width
            xa = np.ones((4, cols))
            xa[:3, :n] = XT
            head = self.heads.batch[0]  # (max(k, 2), width + 1)
            z = np.empty((head.shape[0], cols))
            h_all = None
            if self.p_kind in ("hidden", "residual"):
                rows = width + (4 if self.p_kind == "residual" else 1)
                h_all = np.empty((rows, cols))
                if self.p_kind == "residual":
                    h_all[width + 1 :] = xa[:3]
            for s in range(0, cols, block):
                e = min(cols, s + block)
                h = _run_columns(self.backbone.batch, xa[:, s:e], bufs)  # [h_K; 1]
                z[:, s:e] = head @ h
                if h_all is not None:
                    h_all[: width + 1, s:e] = h
            zp = None if h_all is None else self._p_network(h_all, cols, block)[:n]
        return z[:, :n], zp

    def _block_buffers(self, key: str, mats: tuple, block: int) -> list[tuple]:
        """:func:`_buffers` for ``mats``, kept per thread for full blocks (making them took about
        0.15 ms of a 10,000-row call); a batch shorter than a block gets its own. Reuse is safe:
        a layer writes only its output rows, never the row of ones."""
        if block != _round_up(BLOCK_ROWS, COLUMN_GROUP):
            return _buffers(mats, block)
        kept = self._scratch.__dict__
        bufs = kept.get(key)
        if bufs is None or bufs[0][0].shape[1] != block:  # BLOCK_ROWS was changed meanwhile
            bufs = kept[key] = _buffers(mats, block)
        return bufs

    def _p_output(
        self, z: np.ndarray | None, zp_net: np.ndarray | None, sx_b: np.ndarray, XT: np.ndarray
    ) -> np.ndarray:
        """The P head's S_x (m) before clamping, (N,): from ``z`` for a linear head, from
        ``zp_net`` (:meth:`_forward`'s) for a hidden or residual one."""
        if self.p_kind == "linear":
            assert z is not None  # a linear head's output is a row of z
            return self.yj_p.inverse_transform(z[1])
        if self.p_kind == "physics":
            return self.law.sx(XT[0])
        zp = zp_net
        assert zp is not None  # _forward ran the hidden or residual head's network
        if self.p_kind == "residual":
            zp = self.yj_p.transform(np.clip(sx_b, XT[1], XT[2])) + zp
        return self.yj_p.inverse_transform(zp)

    def _p_network(self, h_all: np.ndarray, n: int, block: int) -> np.ndarray:
        """The hidden or residual P head's network output (n,) from the ``n`` stored columns
        ([h_K; 1], or [h_K; 1; V; lo; hi] for a residual head), ``n`` and ``block`` multiples
        of :data:`COLUMN_GROUP`."""
        assert self.p_layers is not None  # a hidden or residual head has its layers
        mats = self.p_layers.batch
        relu = (*([self.p_first] if self.p_first is not None else []), *mats[:-1])
        bufs = self._block_buffers("p", relu, block)
        out = np.empty(n)
        for s in range(0, n, block):
            e = min(n, s + block)
            h = _run_columns(relu, h_all[:, s:e], bufs)
            out[s:e] = (mats[-1] @ h)[0]
        return out

    def _logit(self, XT: np.ndarray) -> np.ndarray:
        """The gate's logit (N,) from XT (3, N) [V; lo; hi], element-wise in the order of
        :meth:`_logit_one` (module notes)."""
        if self.gate_kind == "constant":
            return np.full(XT.shape[1], self.gate_intercept)
        v, lo, hi = XT
        c = self.gate_coef
        assert c is not None  # only a constant gate has no coefficients
        if self.gate_kind == "speed_width":
            return v * c[0] + lo * c[1] + hi * c[2] + self.gate_intercept
        with np.errstate(over="ignore", invalid="ignore"):
            logit = _quadratic_logit(c, self.gate_intercept, v, lo, hi)
        if not np.isfinite(logit).all():
            gate_features(XT.T, "quadratic")  # raises the named error for inputs too large
        return logit

    # ---------------------------------------------------------------- one input
    def plan_one(self, v: float, lo: float, hi: float) -> float:
        """S_x (m) for one validated scenario, clamped into [lo, hi]."""
        x = np.array((v, lo, hi))
        h = _run_single(self.backbone.single, x, True)
        z = _run_single(self.heads.single, h, False)
        use_p = bool(self.p_kind) and chooses_p(self._logit_one(v, lo, hi), self.threshold)
        if not use_p:
            raw = self.yj_b.inverse_one(float(z[0]))
        elif self.p_kind == "linear":
            raw = self.yj_p.inverse_one(float(z[1]))
        elif self.p_kind == "physics":
            raw = float(self.law.sx(np.array([v]))[0])
        else:
            raw = self._p_network_one(h, x, float(z[0]), lo, hi)
        return min(max(raw, lo), hi)

    def _p_network_one(
        self, h: np.ndarray, x: np.ndarray, z_b: float, lo: float, hi: float
    ) -> float:
        """A hidden or residual P head's S_x (m) before clamping for one scenario."""
        layers = self.p_layers
        assert layers is not None  # a hidden or residual head has its layers
        W1, b1 = self.p_first_single if self.p_first_single else layers.single[0]
        rest = layers.single if self.p_first_single else layers.single[1:]
        inp = np.concatenate([h, x]) if self.p_first_single else h
        r = inp @ W1
        r += b1
        np.maximum(r, 0.0, out=r)
        zp = float(_run_single(rest, r, False)[0])
        if self.p_kind == "residual":
            sx_b = min(max(self.yj_b.inverse_one(z_b), lo), hi)
            zp += float(self.yj_p.transform(np.array([sx_b]))[0])
        return self.yj_p.inverse_one(zp)

    def _logit_one(self, v: float, lo: float, hi: float) -> float:
        """:meth:`_logit` for one scenario, in the same order (the same bits)."""
        if self.gate_kind == "constant":
            return self.gate_intercept
        c = self.gate_coef
        assert c is not None  # only a constant gate has no coefficients
        if self.gate_kind == "speed_width":
            return float(v * c[0] + lo * c[1] + hi * c[2] + self.gate_intercept)
        return float(_quadratic_logit(c, self.gate_intercept, v, lo, hi))


def _quadratic_logit(c: np.ndarray, intercept: float, v: Any, lo: Any, hi: Any) -> Any:
    """A quadratic gate's logit from folded coefficients ``c`` (9,) for the features
    [V, lo, hi, V², V·lo, V·hi, lo², lo·hi, hi²] (:func:`gate_features`); floats or arrays."""
    return (
        v * c[0] + lo * c[1] + hi * c[2]
        + v * v * c[3] + v * lo * c[4] + v * hi * c[5]
        + lo * lo * c[6] + lo * hi * c[7] + hi * hi * c[8]
        + intercept
    )  # fmt: skip


def _gate_parts(gate: Any) -> tuple[str, np.ndarray | None, float]:
    """(kind, folded coefficients, intercept) of a :class:`LogisticGate`: the logit
    coef · (u − mean) / scale + intercept written directly in X's columns or products (a
    constant gate: its constant's logit as the intercept)."""
    if gate.constant_ is not None:
        return "constant", None, gate.constant_logit
    w = gate.coef_ / gate.scale_
    intercept = float(gate.intercept_ - w @ gate.mean_)
    if gate.features == "speed_width":  # u = [V, hi − lo]
        return "speed_width", np.array([w[0], -w[1], w[1]]), intercept
    return "quadratic", w.copy(), intercept


def compile_planner(planner: Any) -> CompiledNetwork:
    """The :class:`CompiledNetwork` of a :class:`GatedPlanner` or :class:`SingleHeadPlanner`;
    a ``ValueError`` if its prepared arrays overflow (:func:`_check_finite`)."""
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is checked for, and refused
        net = _compile(planner)
    _check_finite(net)
    return net


_Pairs = list[tuple[np.ndarray, np.ndarray]]


def _p_head_layers(
    planner: Any, p_kind: str, center: np.ndarray, scale: np.ndarray
) -> tuple[_Pairs, _Layers | None, np.ndarray | None, tuple[np.ndarray, np.ndarray] | None]:
    """(heads, p_layers, p_first, p_first_single) of :class:`CompiledNetwork` for a P head."""
    head_b = planner._heads["b"]
    if p_kind == "linear":
        (Wb, bb), (Wp, bp) = head_b[0], planner._heads["p"][0]
        return [(np.vstack([Wb, Wp]), np.concatenate([bb, bp]))], None, None, None
    if p_kind == "hidden":
        return head_b, _Layers.of(planner._heads["p"]), None, None
    if p_kind == "residual":
        layers = list(planner._heads["p"])
        W1, b1 = layers[0]
        width = W1.shape[1] - 3
        Wx, b1f = _fold_scaler(W1[:, width:], b1, center, scale)
        # Columns for [h_K; 1; V; lo; hi]: the h weights, the (folded) bias, the folded x weights.
        p_first = np.hstack([W1[:, :width], b1f[:, None], Wx])
        p_first_single = (np.ascontiguousarray(np.hstack([W1[:, :width], Wx]).T), b1f)
        return head_b, _Layers.of(layers[1:]), p_first, p_first_single
    return head_b, None, None, None


def _compile(planner: Any) -> CompiledNetwork:
    center, scale = planner.input_scaler.center_, planner.input_scaler.scale_
    backbone: _Pairs = list(planner._backbone)
    W0, b0 = backbone[0]
    backbone[0] = _fold_scaler(W0, b0, center, scale)
    p_kind = getattr(planner, "p_head", "")
    heads, p_layers, p_first, p_first_single = _p_head_layers(planner, p_kind, center, scale)
    yj_b = getattr(planner, "yj_b", None) or planner.target
    yj_p: Any = getattr(planner, "yj_p", None)  # a YeoJohnson with a P head
    parts = [t.log1p_coefficients() for t in ((yj_b, yj_p) if p_kind == "linear" else (yj_b,))]
    yj_log = None if None in parts else np.array(parts).T.copy()  # one column per row of z
    gate_kind, coef, intercept = ("", None, 0.0)
    if p_kind:
        gate_kind, coef, intercept = _gate_parts(planner.gate)
    return CompiledNetwork(
        backbone=_Layers.of(backbone),
        heads=_Layers.of(heads),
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
        threshold=logit_threshold(float(getattr(planner, "tau", 1.0))),
    )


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
    finite_intercept = net.gate_kind == "constant" or math.isfinite(net.gate_intercept)
    if not all(np.isfinite(a).all() for a in arrays) or not finite_intercept:
        raise ValueError(
            "the planner's weights, input scaler and gate overflow when combined (an input_scaler "
            "or gate scale too small for its weights?): its plans would be NaN"
        )
