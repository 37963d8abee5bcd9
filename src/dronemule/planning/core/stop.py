"""Pluggable stopping criteria for the anytime route search (after PyVRP's ``stop`` module).

The protocol is explicit so that the search never reads a criterion's attributes:

* ``start()`` starts the criterion's clock (idempotent: a second call keeps the first start),
  so that a caller can make set-up count against a time limit;
* ``remaining()`` is the wall-clock time left in seconds (``inf`` for criteria without a
  clock; the full budget before ``start()``);
* ``criterion(best_length) -> bool`` is called once per iteration and says whether to stop.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

__all__ = ["StoppingCriterion", "MaxRuntime", "MaxIterations", "NoImprovement",
           "MultipleCriteria", "Deadline", "Budget", "DEFAULT_RUNTIME_S", "default_stop",
           "criterion_of"]

#: the search budget (s) wherever a caller gives none: the library's and the command line's
DEFAULT_RUNTIME_S = 10.0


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


@dataclass
class Deadline:
    """Stop at the ``time.perf_counter()`` instant ``at`` (a clock that started before the
    search, e.g. the command line's, which counts reading and writing too)."""

    at: float

    def start(self) -> None:
        """Nothing to start: the instant is fixed."""

    def remaining(self) -> float:
        """Seconds until ``at``."""
        return max(0.0, self.at - time.perf_counter())

    def __call__(self, best_length: float) -> bool:
        return time.perf_counter() >= self.at


def default_stop() -> MaxRuntime:
    """The criterion of a call that gives none: :data:`DEFAULT_RUNTIME_S` seconds."""
    return MaxRuntime(DEFAULT_RUNTIME_S)


def criterion_of(seconds: float | None = None, iterations: int | None = None
                 ) -> StoppingCriterion:
    """The criterion of a time limit and/or an iteration budget (the default when neither)."""
    crit: list[StoppingCriterion] = []
    if seconds is not None:
        crit.append(MaxRuntime(max(0.0, float(seconds))))
    if iterations is not None:
        crit.append(MaxIterations(int(iterations)))
    if not crit:
        return default_stop()
    return crit[0] if len(crit) == 1 else MultipleCriteria(crit)


def _flat(stop: StoppingCriterion) -> list[StoppingCriterion]:
    if isinstance(stop, MultipleCriteria):
        return [c for s in stop.criteria for c in _flat(s)]
    return [stop]


@dataclass(frozen=True)
class Budget:
    """One stopping criterion as a caller that runs several searches shares it.

    The clock of the criterion becomes a ``deadline`` (``perf_counter`` time) for all the
    searches together; an iteration budget (:class:`MaxIterations`) applies to each search,
    so that the whole plan stays deterministic for a seed; other criteria
    (:class:`NoImprovement`) are copied fresh into each search.

    Attributes
    ----------
    deadline : float or None
        When every search must have ended (None: no clock).
    iterations : int or None
        Iterations of each search.
    seconds : float or None
        Length of the whole time budget when it was read (for minimum shares).
    extra : tuple
        Other criteria, copied into each share.
    """

    deadline: float | None
    iterations: int | None
    seconds: float | None
    extra: tuple[StoppingCriterion, ...] = ()

    @classmethod
    def of(cls, stop: StoppingCriterion | None) -> Budget:
        """Read ``stop`` (default :func:`default_stop`); its clock starts now."""
        stop = default_stop() if stop is None else stop
        if not isinstance(stop, StoppingCriterion):
            raise TypeError("stop must be a stopping criterion (start(), remaining(), "
                            "__call__(best_length)), e.g. MaxRuntime(10)")
        stop.start()
        now = time.perf_counter()
        deadline: float | None = None
        iterations: int | None = None
        extra: list[StoppingCriterion] = []
        for c in _flat(stop):
            if isinstance(c, MaxIterations):
                iterations = c.iterations if iterations is None else min(iterations,
                                                                         c.iterations)
            elif math.isfinite(c.remaining()):
                at = now + c.remaining()
                deadline = at if deadline is None else min(deadline, at)
            else:
                extra.append(c)
        seconds = None if deadline is None else deadline - now
        return cls(deadline, iterations, seconds, tuple(extra))

    def seconds_left(self) -> float:
        """Seconds until the deadline (``inf`` without a clock)."""
        if self.deadline is None:
            return math.inf
        return max(0.0, self.deadline - time.perf_counter())

    def share(self, calls_left: int = 1, overhead_s: float = 0.0) -> StoppingCriterion:
        """The criterion of the next search: an equal share of the time left among the
        ``calls_left`` searches still to come (less ``overhead_s`` each, what a search was seen
        to take beyond its budget), the iteration budget, fresh copies of the others."""
        crit: list[StoppingCriterion] = []
        if self.deadline is not None:
            n = max(1, int(calls_left))
            left = max(0.0, self.deadline - time.perf_counter() - n * overhead_s)
            crit.append(MaxRuntime(left / n))
        if self.iterations is not None:
            crit.append(MaxIterations(self.iterations))
        crit += [copy.deepcopy(c) for c in self.extra]
        if not crit:
            return MaxIterations(0)
        return crit[0] if len(crit) == 1 else MultipleCriteria(crit)
