"""A row's plan depends on that row alone: ``plan_batch(X)[i]`` is the same bits whatever the other
rows, the batch size, the row's place, the block and chunk sizes and the BLAS thread count
(planner.inference.compiled, module notes), for every shipped planner and every head and gate
kind, and under OpenBLAS's Haswell (AVX2 + FMA), Sandybridge (AVX) and Nehalem (SSE) kernels, and
its SkylakeX (AVX-512) ones on a CPU that has them."""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys
from contextlib import ExitStack
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_plan_fast_path import _variants
from threadpoolctl import threadpool_limits

import planner
from planner.catalog import SHIPPED_PLANNERS
from planner.inference import compiled
from planner.inference import planners as planners_module

_VARIANT_NAMES = (
    "constant gate", "quadratic gate", "tau 0", "tau 1", "hidden head", "physics head",
    "single head", "lambda 0 B head", "lambda < 0 P head",
)  # fmt: skip


@functools.cache
def _planner(name: str):
    """A shipped planner, or one of test_plan_fast_path's variants (every head and gate kind)."""
    if name in SHIPPED_PLANNERS:
        return planner.load_pretrained(name)
    return _all_variants()[name]


_all_variants = functools.cache(_variants)


def test_the_variant_names_are_test_plan_fast_paths():
    assert _VARIANT_NAMES == tuple(_all_variants())


def _rows(seed: int, n: int) -> np.ndarray:
    """``n`` valid scenarios [V_s m/s, S_x,min m, S_x,max m], mostly in the design range and some
    far outside it (the same network, other magnitudes)."""
    rng = np.random.default_rng(seed)
    v = rng.uniform(20 / 3.6, 120 / 3.6, n)
    lo = rng.uniform(5.0, 250.0, n)
    hi = lo + rng.uniform(1e-3, 250.0, n)
    wild = rng.random(n) < 0.1
    # Far outside, within the planners' bounds (lc_env.bounds): V_s 1–100 m/s, S_x up to 10 km.
    v[wild] = np.exp(rng.uniform(0.0, np.log(100.0), wild.sum()))
    hi[wild] = np.minimum(hi[wild] * np.exp(rng.uniform(0.0, np.log(1e3), wild.sum())), 1e4)
    return np.column_stack([v, lo, hi])


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    name=st.sampled_from(SHIPPED_PLANNERS + _VARIANT_NAMES),
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 900),
    block=st.sampled_from([2, 3, 17, 100, compiled.BLOCK_ROWS]),
    chunk=st.sampled_from([1, 2, 5, 333, planners_module.CHUNK_ROWS]),
    threads=st.sampled_from([1, 2]),
    data=st.data(),
)
def test_a_row_is_planned_the_same_whatever_the_batch_around_it(
    name, seed, n, block, chunk, threads, data
):
    p = _planner(name)
    X = _rows(seed, n)
    i = data.draw(st.integers(0, n - 1), label="row")
    alone = p.plan_batch(X[i : i + 1])[0]  # the default block, chunk and thread limit
    with ExitStack() as stack:
        stack.enter_context(mock.patch.object(compiled, "BLOCK_ROWS", block))
        stack.enter_context(mock.patch.object(planners_module, "CHUNK_ROWS", chunk))
        stack.enter_context(mock.patch.object(compiled, "LIMIT_BLAS_THREADS", False))
        stack.enter_context(threadpool_limits(threads, user_api="blas"))
        batch = p.plan_batch(X)
        moved = p.plan_batch(np.roll(X, 7, axis=0))[(i + 7) % n]
        details = p.plan_details(X)
    assert batch[i] == alone and moved == alone
    one = p.plan_details(X[i : i + 1])  # plan_details is row-independent too, head included
    assert details.sx[i] == one.sx[0] and details.head[i] == one.head[0]


def test_identical_rows_give_one_value_at_every_batch_size():
    x = np.array([27.0, 67.66, 239.04])
    for name in SHIPPED_PLANNERS:
        p = _planner(name)
        with mock.patch.object(planners_module, "CHUNK_ROWS", 128):  # as 10**7 rows are cut
            chunked = p.plan_batch(np.tile(x, (1000, 1)))
        assert np.array_equal(chunked, p.plan_batch(np.tile(x, (1000, 1)))), name
        values = {
            float(v)
            for n in (1, 2, 3, 383, 384, 385, 1000)
            for v in p.plan_batch(np.tile(x, (n, 1)))
        }
        assert len(values) == 1, name


def _cpu_flags() -> set[str]:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return set()
    line = next((ln for ln in text.splitlines() if ln.startswith("flags")), "")
    return set(line.split(":", 1)[-1].split())


_CHILD = r"""
import json, sys
import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits
import planner
from planner.catalog import SHIPPED_PLANNERS
from planner.inference import compiled

rng = np.random.default_rng(11)
X = np.column_stack([rng.uniform(6, 33, 1000), rng.uniform(5, 250, 1000), np.zeros(1000)])
X[:, 2] = X[:, 1] + rng.uniform(0.01, 250, 1000)
bad = {}
compiled.LIMIT_BLAS_THREADS = False
for name in SHIPPED_PLANNERS:
    p = planner.load_pretrained(name)
    alone = np.array([p.plan_batch(X[i : i + 1])[0] for i in range(len(X))])
    wrong = 0
    for n in (2, 5, 383, 385, 1000):
        for threads in (1, 2):
            with threadpool_limits(threads, user_api="blas"):
                wrong += int((p.plan_batch(X[:n]) != alone[:n]).sum())
    for x in (X[0], X[1], [27.0, 67.66, 239.04]):
        same = {float(v) for n in (1, 2, 3, 385, 1000) for v in p.plan_batch(np.tile(x, (n, 1)))}
        wrong += len(same) - 1
    bad[name] = wrong
kernel = [i.get("architecture") for i in threadpool_info() if i["user_api"] == "blas"]
print(json.dumps({"kernel": kernel, "bad": bad}))
"""


@pytest.mark.slow
@pytest.mark.parametrize(
    "coretype, needs",
    [
        ("Haswell", {"avx2", "fma"}),
        ("Sandybridge", {"avx"}),
        ("Nehalem", {"sse4_2"}),
        ("SkylakeX", {"avx512f", "avx512dq", "avx512bw", "avx512vl", "avx512cd"}),
    ],
)
def test_rows_are_independent_under_openblas_kernels(coretype, needs):
    """OpenBLAS picks its kernels by CPU; OPENBLAS_CORETYPE makes any x86-64 host with the
    instructions run a given family's (Haswell's float32 kernels made rows depend on their
    place; SkylakeX's float64 ones do for column counts that are not a multiple of 8)."""
    missing = needs - _cpu_flags()
    if missing:
        pytest.skip(f"this CPU lacks {sorted(missing)} for OpenBLAS's {coretype} kernels")
    env = {**os.environ, "OPENBLAS_CORETYPE": coretype, "OMP_NUM_THREADS": "2"}
    out = subprocess.run(
        [sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["kernel"] == [coretype]
    assert result["bad"] == dict.fromkeys(SHIPPED_PLANNERS, 0)
