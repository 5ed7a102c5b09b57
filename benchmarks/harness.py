"""Timing helpers and the case registry."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class Result:
    case: str
    figure: str
    slsim_s: float
    baseline_s: float
    baseline: str

    @property
    def ratio(self) -> float:
        return self.slsim_s / self.baseline_s


CASES: dict[str, Callable[[], Result]] = {}


def case(name: str):
    def register(fn):
        CASES[name] = fn
        return fn
    return register


def best_of(fn: Callable[[], object], repeat: int = 5, number: int = 1) -> float:
    """Best (minimum) over ``repeat`` runs of the mean time of ``number``
    calls [s]: the least disturbed run on a shared machine."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return min(times)
