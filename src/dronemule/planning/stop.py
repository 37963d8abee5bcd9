"""Pluggable stopping criteria for the anytime route search (after PyVRP's ``stop`` module).

The protocol is explicit so that the search never reads a criterion's attributes:

* ``start()`` starts the criterion's clock (idempotent: a second call keeps the first start),
  so that a caller can make set-up count against a time limit;
* ``remaining()`` is the wall-clock time left in seconds (``inf`` for criteria without a
  clock; the full budget before ``start()``);
* ``criterion(best_length) -> bool`` is called once per iteration and says whether to stop.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable


@runtime_checkable
class StoppingCriterion(Protocol):
    """What the search calls: ``start()``, ``remaining()`` and ``criterion(best_length)``."""

    def start(self) -> None: ...

    def remaining(self) -> float: ...

    def __call__(self, best_length: float) -> bool: ...


@dataclass
class MaxRuntime:
    """Stop after ``seconds`` of wall-clock time, counted from ``start()`` (or the first call)."""

    seconds: float
    started_at: float | None = None

    def __post_init__(self) -> None:
        if not self.seconds >= 0:
            raise ValueError("max runtime must be >= 0")

    def start(self) -> None:
        """Start the clock now (no-op once started)."""
        if self.started_at is None:
            self.started_at = time.perf_counter()

    def remaining(self) -> float:
        """Seconds left (the full budget before the clock starts)."""
        if self.started_at is None:
            return float(self.seconds)
        return max(0.0, self.seconds - (time.perf_counter() - self.started_at))

    def __call__(self, best_length: float) -> bool:
        self.start()
        return time.perf_counter() - self.started_at >= self.seconds  # type: ignore[operator]


@dataclass
class MaxIterations:
    """Stop after ``iterations`` calls; deterministic, unlike a time limit."""

    iterations: int
    _count: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        if self.iterations < 0:
            raise ValueError("max iterations must be >= 0")

    def start(self) -> None:
        """Nothing to start: iterations are counted by the calls."""

    def remaining(self) -> float:
        """No clock: always ``inf``."""
        return math.inf

    def __call__(self, best_length: float) -> bool:
        self._count += 1
        return self._count > self.iterations


@dataclass
class NoImprovement:
    """Stop after ``iterations`` consecutive calls without a better length."""

    iterations: int
    _best: float = field(default=float("inf"), init=False)
    _since: int = field(default=0, init=False)

    def start(self) -> None:
        """Nothing to start."""

    def remaining(self) -> float:
        """No clock: always ``inf``."""
        return math.inf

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

    def start(self) -> None:
        """Start every criterion's clock."""
        for c in self.criteria:
            c.start()

    def remaining(self) -> float:
        """Smallest time left among the criteria (``inf`` if none has a clock)."""
        return min((c.remaining() for c in self.criteria), default=math.inf)

    def __call__(self, best_length: float) -> bool:
        # evaluate all so that stateful criteria (clocks, counters) all advance
        return any([c(best_length) for c in self.criteria])
