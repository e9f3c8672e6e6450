"""Timing primitives of the performance harness: warm-up, repeats, and min / median / max."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["Timing", "measure", "per_call_ns"]


@dataclass(frozen=True)
class Timing:
    """Wall times (s) of ``repeat`` runs of ``n`` operations each."""

    n: int
    seconds: tuple[float, ...]

    @property
    def min(self) -> float:
        return min(self.seconds)

    @property
    def median(self) -> float:
        return statistics.median(self.seconds)

    @property
    def max(self) -> float:
        return max(self.seconds)

    def rates(self) -> dict[str, float]:
        """Operations per second: best (from the fastest run), median and worst."""
        return {"min": self.n / self.max, "median": self.n / self.median, "max": self.n / self.min}

    def as_dict(self) -> dict[str, float]:
        return {"n": self.n, "min_s": self.min, "median_s": self.median, "max_s": self.max}


def measure(run: Callable[[int], object], n: int, repeat: int = 5, warmup: int = 1) -> Timing:
    """Time ``run(n)`` ``repeat`` times after ``warmup`` untimed calls of ``run(max(1, n // 10))``."""
    if n < 1 or repeat < 1 or warmup < 0:
        raise ValueError(f"need n >= 1, repeat >= 1, warmup >= 0, got {n}, {repeat}, {warmup}")
    for _ in range(warmup):
        run(max(1, n // 10))
    seconds = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        run(n)
        seconds.append(time.perf_counter() - t0)
    return Timing(n, tuple(seconds))


def per_call_ns(call: Callable[[], object], n: int, warmup: int = 100) -> list[int]:
    """Individual wall times (ns) of ``n`` calls of ``call()``, after ``warmup`` calls."""
    for _ in range(warmup):
        call()
    out = []
    clock = time.perf_counter_ns
    for _ in range(n):
        t0 = clock()
        call()
        out.append(clock() - t0)
    return out
