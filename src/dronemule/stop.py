"""Pluggable stopping criteria for the anytime route search (after PyVRP's ``stop`` module).

A criterion is called once per iteration with the current best length and returns True
when the search should stop. Criteria are stateful (they start their clock on first call).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol


class StoppingCriterion(Protocol):
    """Anything called as ``criterion(best_length) -> bool``."""

    def __call__(self, best_length: float) -> bool: ...


@dataclass
class MaxRuntime:
    """Stop after ``seconds`` of wall-clock time, counted from ``start`` (default: first call)."""

    seconds: float
    start: float | None = None

    def __post_init__(self) -> None:
        if not self.seconds >= 0:
            raise ValueError("max runtime must be >= 0")

    def __call__(self, best_length: float) -> bool:
        if self.start is None:
            self.start = time.perf_counter()
        return time.perf_counter() - self.start >= self.seconds

    def remaining(self) -> float:
        """Seconds left (the full budget before the first call)."""
        if self.start is None:
            return self.seconds
        return max(0.0, self.seconds - (time.perf_counter() - self.start))


@dataclass
class MaxIterations:
    """Stop after ``iterations`` calls; deterministic, unlike a time limit."""

    iterations: int
    _count: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        if self.iterations < 0:
            raise ValueError("max iterations must be >= 0")

    def __call__(self, best_length: float) -> bool:
        self._count += 1
        return self._count > self.iterations


@dataclass
class NoImprovement:
    """Stop after ``iterations`` consecutive calls without a better length."""

    iterations: int
    _best: float = field(default=float("inf"), init=False)
    _since: int = field(default=0, init=False)

    def __call__(self, best_length: float) -> bool:
        margin = 1e-12 * max(1.0, abs(self._best)) if self._best < float("inf") else 0.0
        if best_length < self._best - margin:
            self._best, self._since = best_length, 0
        else:
            self._since += 1
        return self._since >= self.iterations


@dataclass
class MultipleCriteria:
    """Stop as soon as any of the criteria says so."""

    criteria: list[StoppingCriterion]

    def __call__(self, best_length: float) -> bool:
        # evaluate all so that stateful criteria (clocks, counters) all advance
        return any([c(best_length) for c in self.criteria])

    def remaining(self) -> float:
        """Smallest remaining time among the time-based criteria (inf if none)."""
        rem = [c.remaining() for c in self.criteria if hasattr(c, "remaining")]
        return min(rem) if rem else float("inf")
