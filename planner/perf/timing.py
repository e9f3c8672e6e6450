"""Timing primitives of the performance harness: warm-up, repeats, and min / median / max."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

__all__ = [
    "Timing",
    "measure",
    "measure_interleaved",
    "paired_ratio",
    "per_call_ns_interleaved",
]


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


def measure_interleaved(
    runs: dict[str, tuple[Callable[[], object], int]], rounds: int = 5
) -> dict[str, Timing]:
    """Time several functions round by round, so that drift in the machine's speed (frequency,
    neighbours) hits each of them alike. ``runs`` maps a name to ``(call, n)``: each round runs
    ``call()`` n times per name, in turn; a warm-up round goes first. Returns one
    :class:`Timing` of n operations per name, one wall time per round."""
    if rounds < 1 or any(n < 1 for _, n in runs.values()):
        raise ValueError(f"need rounds >= 1 and n >= 1, got {rounds} and {runs}")
    for call, _ in runs.values():
        call()
    seconds: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(rounds):
        for name, (call, n) in runs.items():
            t0 = time.perf_counter()
            for _ in range(n):
                call()
            seconds[name].append(time.perf_counter() - t0)
    return {name: Timing(runs[name][1], tuple(s)) for name, s in seconds.items()}


def paired_ratio(num: Timing, den: Timing) -> dict[str, float]:
    """Per-operation time ratio num / den round by round (timings of
    :func:`measure_interleaved`): median, min and max over the rounds."""
    r = [(a / num.n) / (b / den.n) for a, b in zip(num.seconds, den.seconds)]
    return {"median": statistics.median(r), "min": min(r), "max": max(r)}


def per_call_ns_interleaved(
    calls: dict[str, Callable[[], object]], n: int, warmup: int = 100
) -> dict[str, list[int]]:
    """Individual wall times (ns) of ``n`` calls of each function, alternating call by call."""
    for _ in range(warmup):
        for call in calls.values():
            call()
    out: dict[str, list[int]] = {name: [] for name in calls}
    clock = time.perf_counter_ns
    for _ in range(n):
        for name, call in calls.items():
            t0 = clock()
            call()
            out[name].append(clock() - t0)
    return out
