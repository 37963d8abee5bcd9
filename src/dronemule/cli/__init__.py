"""Command-line interface: a thin layer over the public API.

Every sub-command lives in its own module with ``register(subparsers)``. Errors are one
``error: ...`` line on stderr with exit code 2 (bad input or usage) or 3 (no solution).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
from typing import NoReturn

from ..errors import DronemuleError

#: process start, so that time limits can count the whole process
T_PROCESS = time.perf_counter()

_COMMANDS = ("plan", "replan", "demo", "cetsp", "range", "reproduce", "serve", "warmup")


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one ``error:`` line (exit 2)."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"error: {self.prog}: {message} (see --help)\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The ``dronemule`` parser with every sub-command of ``_COMMANDS``."""
    from .. import __version__

    parser = _Parser(prog="dronemule", description="Plan UAV data-collection flights over IoT "
                     "sensors with communication ranges (close-enough TSP).")
    parser.add_argument("--version", action="version", version=f"dronemule {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in _COMMANDS:
        importlib.import_module(f".{name}", __name__).register(sub)
    return parser


def _process_age() -> float:
    """Seconds since this process started (Linux /proc; 0 where unknown)."""
    try:
        with open("/proc/self/stat") as fh:
            start_ticks = float(fh.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as fh:
            uptime = float(fh.read().split()[0])
        age = uptime - start_ticks / os.sysconf("SC_CLK_TCK")
        return age if 0.0 <= age < 3600.0 else 0.0
    except (OSError, ValueError, IndexError):
        return 0.0


def _join_negative_points(argv: list[str]) -> list[str]:
    """Let ``--start -38.1,144.3`` through: argparse would take the value for an option."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if (a in ("--start", "--end") and i + 1 < len(argv) and argv[i + 1][:1] == "-"
                and argv[i + 1][1:2].isdigit() | (argv[i + 1][1:2] == ".")):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``dronemule`` console script; returns the exit code."""
    global T_PROCESS
    # time limits count the whole process, interpreter start-up and imports included
    T_PROCESS = time.perf_counter() - (_process_age() if argv is None else 0.0)
    parser = build_parser()
    try:
        try:
            args = parser.parse_args(_join_negative_points(
                list(sys.argv[1:] if argv is None else argv)))
        except SystemExit as exc:  # usage errors (already reported) and --help/--version
            return int(exc.code or 0) if not isinstance(exc.code, str) else 2
        if not getattr(args, "func", None):
            parser.print_help(sys.stderr)
            return 2
        importlib.import_module("..warmup", __name__).note_if_cold(args)  # once, cold cache
        return int(args.func(args) or 0)
    except DronemuleError as exc:
        msg = " ".join(str(exc).split())
        sys.stderr.write(f"error: {msg}\n")
        return exc.exit_code
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130
    except BrokenPipeError:
        return 1
    except (MemoryError, OSError) as exc:
        sys.stderr.write(f"error: {type(exc).__name__}: {' '.join(str(exc).split())}\n")
        return 1
    except Exception as exc:  # noqa: BLE001 - one line, never a traceback, unless debugging
        if os.environ.get("DRONEMULE_DEBUG"):
            raise
        sys.stderr.write(f"error: internal error ({type(exc).__name__}: "
                         f"{' '.join(str(exc).split())}); rerun with DRONEMULE_DEBUG=1\n")
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
