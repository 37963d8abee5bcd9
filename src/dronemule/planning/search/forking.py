"""Helper processes of the route search: forked children on a pipe (window worker, twin).

A forked child inherits the search's state and its compiled kernels as they are, so it starts
at once; it ignores Ctrl-C (the parent's to handle) and is ended by the parent: a message it
understands, EOF on its pipe, or at last SIGTERM.
"""

from __future__ import annotations

import multiprocessing
import signal
import threading
from collections.abc import Callable
from typing import Any


def fork_allowed() -> bool:
    """Can the search fork a helper process here? POSIX fork and no other Python thread (a
    fork copies only this thread: a lock another one holds would never be released)."""
    return ("fork" in multiprocessing.get_all_start_methods()
            and threading.active_count() == 1)


def _child(target: Callable[..., None], conn: Any, args: tuple) -> None:
    """The child's body: Ctrl-C ignored, then ``target(conn, *args)``, the pipe closed."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        target(conn, *args)
    finally:
        conn.close()


class Forked:
    """A forked child running ``target(conn, *args)``, the parent's end of the pipe in
    ``conn`` (both ways when ``duplex``, else the child only sends)."""

    def __init__(self, target: Callable[..., None], args: tuple = (), duplex: bool = True):
        """Fork now (OSError when the system cannot)."""
        mp = multiprocessing.get_context("fork")
        self.conn, child = mp.Pipe(duplex=duplex)
        self.proc = mp.Process(target=_child, args=(target, child, args), daemon=True)
        self.proc.start()
        child.close()

    def end(self, grace: float = 0.0) -> None:
        """Close the pipe and end the child: wait up to ``grace`` seconds for it to stop by
        itself (it sees EOF), then terminate it."""
        self.conn.close()
        if grace > 0:
            self.proc.join(timeout=grace)
        if self.proc.is_alive():
            self.proc.terminate()
        self.proc.join(timeout=2.0)
