"""Form fields of the web app to command-line arguments, validated as the CLI validates them.

A field is named after a long option of ``dronemule plan`` (or ``optimize-range``) with dashes
as underscores; its value is passed as ``--option=value`` (flags: ``true``/``false``). The
arguments are parsed by the sub-command's own argparse definition and the sensors file is read
by the CLI's loader, so bad input gives the same one-line error as the command line. Request
strings never become file names: the upload is stored under a server-chosen name, and the
error text shows the uploaded file's name in place of that path.
"""

from __future__ import annotations

import argparse
import importlib
import re
from collections.abc import Mapping
from pathlib import Path, PurePath
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = [
    "COMMANDS",
    "SUFFIXES",
    "command_parser",
    "form_to_argv",
    "options",
    "preview",
    "public_message",
    "safe_display_name",
    "upload_suffix",
    "validate",
]

#: web command -> (CLI sub-command, module of dronemule.cli that registers it)
COMMANDS = {"plan": ("plan", "plan"), "range": ("optimize-range", "range")}
#: options the server sets itself, or that would name a file or another host from a request
_RESERVED = {"output", "quiet", "scenario", "help", "version", "dask"}
#: input suffixes the loader knows; the stored copy gets one of these, never the request's
SUFFIXES = (".csv", ".txt", ".geojson", ".json", ".cetsp")
_TRUE, _FALSE = {"1", "true", "on", "yes"}, {"0", "false", "off", "no"}
#: options that take a list of points or a file on the command line: only the list here
_POINT_LISTS = {"bases"}
_POINT_LIST = re.compile(r"^\s*[-+0-9.eE]+\s*,\s*[-+0-9.eE]+\s*(;\s*[-+0-9.eE]+\s*,\s*"
                         r"[-+0-9.eE]+\s*)*;?\s*$")


class _RaisingParser(argparse.ArgumentParser):
    """argparse that raises the CLI's usage error as an InputError instead of exiting."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise InputError(f"{self.prog}: {message} (see --help)")

    def exit(self, status: int = 0, message: str | None = None) -> None:  # type: ignore[override]
        raise InputError(" ".join((message or f"{self.prog}: exit {status}").split()))


def command_parser(command: str) -> argparse.ArgumentParser:
    """The argparse parser of the CLI sub-command behind a web command (``plan``/``range``)."""
    cli_name, module = COMMANDS[command]
    root = _RaisingParser(prog="dronemule")
    sub = root.add_subparsers(dest="command", parser_class=_RaisingParser)
    importlib.import_module(f"dronemule.cli.{module}").register(sub)
    return sub.choices[cli_name]


def _fields(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    out: dict[str, argparse.Action] = {}
    for act in parser._actions:
        for opt in act.option_strings:
            if opt.startswith("--"):
                name = opt[2:].replace("-", "_")
                if name not in _RESERVED and act.dest not in _RESERVED:
                    out[name] = act
    return out


def _is_flag(act: argparse.Action) -> bool:
    return act.nargs == 0


def options(command: str) -> list[dict[str, Any]]:
    """The fields a web form may send for ``command``, for the page to render."""
    parser = command_parser(command)
    seen: set[int] = set()
    out = []
    for name, act in _fields(parser).items():
        if id(act) in seen:  # an alias such as --lambda for --weight
            continue
        seen.add(id(act))
        default = act.default if isinstance(act.default, (int, float, str, bool)) else None
        out.append({"name": name, "flag": _is_flag(act), "help": act.help or "",
                    "choices": list(act.choices) if act.choices else None,
                    "default": default, "metavar": act.metavar if isinstance(act.metavar, str)
                    else None})
    return out


def form_to_argv(command: str, fields: Mapping[str, str]) -> list[str]:
    """Command-line arguments (after the sensors file) for the form ``fields``.

    Empty values are left out, so the CLI's default applies.
    """
    known = _fields(command_parser(command))
    argv: list[str] = []
    for name, raw in fields.items():
        act = known.get(name)
        if act is None:
            raise InputError(f"unknown field '{name}' for {COMMANDS[command][0]}",
                             field=str(name)[:60])
        value = str(raw).strip()
        if value == "":
            continue
        opt = "--" + name.replace("_", "-")
        if _is_flag(act):
            if value.lower() in _TRUE:
                argv.append(opt)
            elif value.lower() not in _FALSE:
                raise InputError(f"{opt} is a switch: expected true or false, got {value[:40]!r}",
                                 field=name)
            continue
        if name in _POINT_LISTS and not _POINT_LIST.match(value):
            raise InputError(f"{opt}: expected points 'A,B;A,B' (a file cannot be named here), "
                             f"got {value[:40]!r}", field=name)
        argv.append(f"{opt}={value}")
    return argv


_CTRL = re.compile(r"[\x00-\x1f\x7f]")


def safe_display_name(filename: str | None) -> str:
    """The upload's base name for messages (text only; never used as a path)."""
    base = PurePath(str(filename or "").replace("\\", "/")).name
    base = _CTRL.sub("", base).strip()[:120]
    return base or "sensors"


def upload_suffix(display: str) -> str:
    """One of :data:`SUFFIXES` for the stored copy, or the CLI's unknown-file-type error."""
    suf = PurePath(display).suffix.lower()
    if suf in SUFFIXES:
        return SUFFIXES[SUFFIXES.index(suf)]
    _file_kind(PurePath(display))  # raises the CLI's error for an unknown file type
    raise InputError("unknown file type", file=display)  # pragma: no cover - never reached


def _deployment_module() -> Any:
    for name in ("dronemule.mission.deployment", "dronemule.io.deployment"):
        try:
            return importlib.import_module(name)
        except ModuleNotFoundError:
            continue
    raise ModuleNotFoundError("dronemule deployment loader")


def _file_kind(path: Any) -> str:
    return _deployment_module()._file_kind(Path(path))


def public_message(text: str, stored: Path, display: str) -> str:
    """One line of error text with the stored upload's path replaced by the upload's name."""
    for p in {str(stored), str(stored.resolve())}:
        text = text.replace(p, display)
    return " ".join(text.split())


def validate(command: str, stored: Path, display: str, argv: list[str]) -> dict[str, Any]:
    """Parse ``argv`` and read the sensors as the CLI would; InputError for bad input.

    Returns ``{"geographic": bool, "n": int, "altitude": float}``.
    """
    from ..cli.common import load_from_args, positive

    parser = command_parser(command)
    try:
        args = parser.parse_args([str(stored), *argv, f"--output={stored.parent / 'out'}"])
        if command == "plan":
            positive("time-limit", args.time_limit)
            positive("candidates", args.candidates)
            if args.max_iterations is not None and args.max_iterations < 0:
                raise InputError("--max-iterations must be >= 0", field="max-iterations")
            if args.export:
                from ..mission.export import parse_export_list

                parse_export_list(args.export)
            a1 = getattr(importlib.import_module("dronemule.cli.plan"), "_a1_params", None)
            if a1 is not None:
                a1(args)
            dep = load_from_args(args)
            if args.export and not dep.geographic:
                raise InputError("--export needs geographic input (GeoJSON, or CSV with "
                                 "lat,lon)", field="export")
            if args.export and args.altitude <= 0:
                raise InputError("--export needs a flight --altitude above 0 m",
                                 field="altitude")
        else:
            positive("iterations", args.iterations)
            positive("grid", args.grid)
            rng = importlib.import_module("dronemule.cli.range")
            if hasattr(rng, "_scenario"):
                rng._scenario(args)
            dep = load_from_args(args, range_m=max(args.altitude, 0.0))
    except InputError as exc:
        raise InputError(public_message(str(exc), stored, display)) from None
    return {"geographic": bool(dep.geographic), "n": int(dep.problem.n),
            "altitude": float(args.altitude), "export": args.export if command == "plan"
            else None}


def preview(stored: Path, display: str, range_m: float | None) -> dict[str, Any]:
    """The sensors of an upload as map data (before any plan), for picking start and end."""
    from ..io.cetsp_reader import read_cetsp
    from ..io.geojson_reader import read_geojson, read_latlon_csv
    from ..io.sensors_csv import read_metric_csv
    from ..plotting.html import map_data

    try:
        kind = _file_kind(stored)
        start = None
        if kind == "cetsp":
            pr = read_cetsp(stored)
            sensors = [{"id": i, "x": float(x), "y": float(y), "range_m": float(r)}
                       for i, (x, y), r in zip(pr.ids, pr.centers, pr.ranges)]
            start = [float(pr.start[0]), float(pr.start[1])]
        elif kind == "metric":
            ms = read_metric_csv(stored)
            sensors = [{"id": i, "x": float(x), "y": float(y), "range_m": _range(r, range_m)}
                       for i, (x, y), r in zip(ms.ids, ms.xy, ms.range_m)]
        else:
            gs = read_geojson(stored) if kind == "geojson" else read_latlon_csv(stored)
            sensors = [{"id": i, "x": 0.0, "y": 0.0, "lat": float(a), "lon": float(b),
                        "range_m": _range(r, range_m)}
                       for i, a, b, r in zip(gs.ids, gs.lat, gs.lon, gs.range_m)]
    except InputError as exc:
        raise InputError(public_message(str(exc), stored, display)) from None
    geographic = kind not in ("cetsp", "metric")
    doc = {"sensors": sensors, "path": []}
    data = map_data(doc, title=f"{display}: {len(sensors)} sensors", geographic=geographic)
    data["summary"] = []
    return {"map": data, "geographic": geographic, "n": len(sensors), "start": start}


def _range(r: float, default: float | None) -> float | None:
    r = float(r)
    if np.isfinite(r):
        return r
    return default
