"""Progress printer for long searches: a current-best line on stderr, at most once a second,
and one line when a planning phase starts (the single-flight search, the upload candidates,
the sorties)."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO


def announce(progress: Any, phase: str, detail: str) -> None:
    """Tell ``progress`` that a planning phase starts, if it listens (a ``phase`` method)."""
    hook = getattr(progress, "phase", None)
    if callable(hook):
        hook(phase, detail)


class ProgressPrinter:
    """Callable ``(elapsed_s, best_length, iteration)`` that prints a current-best line.

    On a terminal the line is rewritten in place; otherwise one line every ``every`` seconds.
    """

    def __init__(self, stream: TextIO | None = None, every: float = 1.0,
                 label: str = "search") -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.every = every if self.tty else max(every, 5.0)
        self.label = label
        self._last = -float("inf")
        self._printed = False

    def __call__(self, elapsed: float, best: float, iteration: int) -> None:
        now = time.perf_counter()
        if now - self._last < self.every:
            return
        self._last = now
        line = f"{self.label}: {elapsed:7.1f} s  best {best:,.3f}  iteration {iteration}"
        if self.tty:
            self.stream.write("\r" + line + "\x1b[K")
        else:
            self.stream.write(line + "\n")
        self.stream.flush()
        self._printed = True

    def phase(self, name: str, detail: str) -> None:
        """A new phase: one line now, and its name labels the current-best lines after it."""
        if self.tty and self._printed:
            self.stream.write("\n")
        self.stream.write(f"{name}: {detail}\n")
        self.stream.flush()
        self.label = name
        self._printed = False
        self._last = -float("inf")

    def close(self) -> None:
        """End the in-place line on a terminal."""
        if self.tty and self._printed:
            self.stream.write("\n")
            self.stream.flush()
