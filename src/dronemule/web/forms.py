"""Form fields of the web app to a job spec (:mod:`.spec`), validated as the command line
validates them.

A field is named after a :class:`~dronemule.mission.planner.PlanOptions` field, an argument of
:func:`~dronemule.mission.deployment.load_deployment` (``range``, ``altitude``, ``start``,
``end``, ``closed``, ``crs``) or the budget (``time_limit``, ``max_iterations``), the option of
``dronemule plan`` (or ``optimize-range``) with dashes as underscores. A posted form is
checked in the server before any job is queued: the values are converted with the option's
type (the command line's message for a bad one), the sensors file is read, the PlanOptions
built and the exports checked, so bad input is one error line at once. Request strings
never become file names: the upload is stored under a server-chosen name, the error text
shows the uploaded file's name in place of that path, and bases are a list of points only.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path, PurePath
from typing import Any

import numpy as np

from ..energy.model import Scenario
from ..errors import InputError
from ..io.bases import parse_point
from ..mission.planner import PlanOptions
from .spec import deployment_of, options_of, options_spec, public_message, scenario_of

__all__ = [
    "COMMANDS",
    "FIELDS",
    "SUFFIXES",
    "Field",
    "continue_spec",
    "convert",
    "job_spec",
    "options",
    "parse_list",
    "preview",
    "public_message",
    "safe_display_name",
    "upload_suffix",
]

#: web command -> the command-line sub-command it stands for (named in error messages)
COMMANDS = {"plan": "plan", "range": "optimize-range"}
#: input suffixes the loader knows; the stored copy gets one of these, never the request's
SUFFIXES = (".csv", ".txt", ".geojson", ".json", ".cetsp")
_TRUE, _FALSE = {"1", "true", "on", "yes"}, {"0", "false", "off", "no"}
_POINT_LIST = re.compile(r"^\s*[-+0-9.eE]+\s*,\s*[-+0-9.eE]+\s*(;\s*[-+0-9.eE]+\s*,\s*"
                         r"[-+0-9.eE]+\s*)*;?\s*$")
_NONE = object()


@dataclass(frozen=True)
class Field:
    """One form field: its name, kind (``float``, ``int``, ``text``, ``flag``, ``choice``,
    ``point``, ``points``), default, choices and help; ``aliases`` are the command line's
    other spellings of the option, named in its error messages; ``label`` the page's label
    (words with the unit); a ``hidden`` field (a deprecated spelling) is accepted but not
    listed."""

    name: str
    kind: str
    help: str
    default: Any = None
    choices: tuple[str, ...] | None = None
    metavar: str | None = None
    aliases: tuple[str, ...] = ()
    label: str = ""
    hidden: bool = False
    #: the value that applies when the field is left empty, shown greyed in it (a field
    #: whose default is None, e.g. the scenario's value)
    shown: Any = None

    @property
    def title(self) -> str:
        """The page's label: words with the unit (``Battery per sortie (J)``)."""
        return self.label or self.name.replace("_", " ").capitalize()

    @property
    def option(self) -> str:
        """The command-line option (``--max-iterations``)."""
        return "--" + self.name.replace("_", "-")

    def to_api(self) -> dict[str, Any]:
        """The field as ``GET /api/options`` lists it."""
        default = self.default if isinstance(self.default, (int, float, str, bool)) else None
        shown = self.shown if self.shown is not None else default
        hint = None if shown is None or self.kind == "flag" else \
            f"{shown:g}" if isinstance(shown, float) else str(shown)
        return {"name": self.name, "label": self.title, "flag": self.kind == "flag",
                "help": self.help, "placeholder": hint,
                "choices": list(self.choices) if self.choices else None, "default": default,
                "metavar": self.metavar}


_PLAN_DEFAULTS = {f.name: f.default for f in dataclasses.fields(PlanOptions)}


def _o(name: str, kind: str, help: str, **kw: Any) -> Field:
    """A field of PlanOptions, with its default."""
    return Field(name, kind, help, default=_PLAN_DEFAULTS[name], **kw)


def _deployment_fields(need_range: bool) -> tuple[Field, ...]:
    out = [Field("range", "float", "communication range in metres (a range_m column "
                 "overrides it)", metavar="M")] if need_range else []
    return (*out,
            Field("altitude", "float", "UAV altitude above the sensors / take-off point "
                  "(default 0)", default=0.0, metavar="M"),
            Field("start", "point", "take-off point: X,Y metres, or LAT,LON for geographic "
                  "input", metavar="X,Y"),
            Field("end", "point", "landing point (omitted: back to the start, a closed tour)",
                  metavar="X,Y"),
            Field("closed", "flag", "closed tour that ends at the start", default=False),
            Field("crs", "text", "projected CRS for geographic input (default: UTM zone of "
                  "the centre)", metavar="EPSG:XXXX"))


_METHODS = ("paper", "exact", "best")
_SCENARIO = Scenario()   # the defaults a range job's choices show

#: the fields of each web command, in the order the page shows them
FIELDS: dict[str, tuple[Field, ...]] = {
    "plan": (
        *_deployment_fields(True),
        _o("method", "choice", "paper: the paper's two steps with K candidates; exact: same "
           "order, exact points; best: route search (default)", choices=_METHODS),
        _o("candidates", "int", "candidate points per boundary for method paper (default 16)",
           metavar="K", aliases=("-K",)),
        _o("seed", "int", "random seed of the route search"),
        Field("time_limit", "float", "seconds for the whole job, shared among the searches "
              "(default 10, or none when max_iterations is given)", metavar="S"),
        Field("max_iterations", "int", "iteration budget of each search (deterministic; "
              "without a time limit it replaces it)", metavar="N"),
        _o("tsp_backend", "choice", "order of visit: OR-Tools routing, the greedy + "
           "2-opt/Or-opt backend, or auto (OR-Tools up to 300 sensors)",
           choices=("auto", "ortools", "greedy")),
        Field("export", "text", "flight-plan files beside plan.json for geographic input: "
              "plan,waypoints,kml,geojson,csv or all (default all)", metavar="LIST"),
        _o("speed_mps", "float", "cruise speed (default the scenario's, 16.67 m/s)",
           metavar="M/S", aliases=("--speed",)),
        _o("data_bits", "float", "bits each sensor uploads where the file gives none "
           "(default 4e5)", metavar="B"),
        _o("channels", "int", "receiver channels: uploads at the same time (default 1)",
           metavar="K"),
        _o("ideal_upload", "flag", "the paper's assumption A1: uploads take no time"),
        _o("ensure_a1", "flag", "plan on regions shrunk by V T_n / 2, then the holds"),
        _o("home_amsl_m", "float", "take-off point altitude above mean sea level, for exports",
           metavar="M", aliases=("--home-amsl",)),
        _o("firmware", "choice", "autopilot named in the .plan export (default ardupilot)",
           choices=("ardupilot", "px4", "generic")),
        _o("battery_j", "float", "battery energy of one sortie before the reserve (default "
           "213,444 J)", metavar="J"),
        _o("reserve", "float", "share of the battery kept in reserve, in [0, 1) (default 0.2)",
           metavar="F"),
        _o("bases", "points", "where sorties take off, land and swap batteries: 'X,Y;X,Y' "
           "(LAT,LON;... for geographic input; default the start, and the end of an open "
           "path)", metavar="LIST"),
        _o("uavs", "int", "UAVs flying the sorties (default 1)", metavar="M"),
        _o("swap_s", "float", "battery swap time between two sorties of a UAV (default 300 s)",
           metavar="S"),
        _o("objective", "choice", "when the plan needs sorties: least sorties then energy, or "
           "least makespan", choices=("energy", "time")),
        _o("margin_m", "float", "position margin in metres: every upload at least this far "
           "inside its sensor's range (GNSS error, waypoint radius; default 5)", metavar="M",
           aliases=("--margin",)),
    ),
    "range": (
        *_deployment_fields(False),
        Field("snr_db", "float", "target SNR in dB (default 6)", metavar="S"),
        Field("weight", "float", "weight of the sensors' energy (default 1e6)",
              metavar="LAMBDA", aliases=("--lambda",)),
        Field("sensor_term", "choice", "cost counts one sensor's energy (per_sensor) or the "
              "sum over the sensors", default=_SCENARIO.cost.sensor_term,
              choices=("per_sensor", "sum")),
        Field("data_bits", "float", "bits per sensor upload (default 4e5)", metavar="B"),
        Field("eta", "float", "path-loss exponent (default 2.5)"),
        Field("bandwidth", "float", "signal bandwidth W in Hz (default 125e3)", metavar="HZ"),
        Field("p_max_dbm", "float", "sensor max power (18.5 dBm)"),
        Field("e_max", "float", "UAV battery energy E_max (default 213444 J)", metavar="J"),
        Field("d_max", "float", "UAV range D_max for c = E_max / D_max (default 30000 m)",
              metavar="M"),
        Field("uav_model", "choice", "UAV energy: linear c D - c0 (default) or rotary-wing",
              default=_SCENARIO.uav.model, choices=("linear", "rotary")),
        Field("speed_mps", "float", "cruise speed (default the scenario's, 16.67 m/s)",
              metavar="M/S", aliases=("--speed",)),
        Field("speed_kmh", "float", "deprecated: the cruise speed in km/h (use speed_mps)",
              metavar="KM/H", hidden=True),
        Field("method", "choice", "planner at each range", default="best", choices=_METHODS),
        Field("candidates", "int", "candidate points per boundary for method paper",
              default=16, metavar="K", aliases=("-K",)),
        Field("iterations", "int", "route-search iterations per range for method best "
              "(default 300; deterministic)", default=300, metavar="N"),
        Field("grid", "int", "coarse grid size (41)", default=41, metavar="N"),
        Field("seed", "int", "random seed", default=0),
    ),
}
#: the page's labels: words with the unit (the field names stay the API)
_LABELS: dict[str, dict[str, str]] = {
    "plan": {"range": "Communication range (m)", "altitude": "Flight altitude (m)",
             "start": "Take-off point", "end": "Landing point",
             "closed": "Closed tour (back to the start)", "crs": "Projected CRS (EPSG code)",
             "method": "Method", "candidates": "Candidate points per boundary",
             "seed": "Random seed", "time_limit": "Time limit (s)",
             "max_iterations": "Iterations per search", "tsp_backend": "Order of visit (solver)",
             "export": "Flight-plan exports (list)", "speed_mps": "Cruise speed (m/s)",
             "data_bits": "Data per sensor (bits)", "channels": "Receiver channels",
             "ideal_upload": "Ideal upload (uploads take no time)",
             "ensure_a1": "Ensure the whole upload in range (holds)",
             "home_amsl_m": "Take-off altitude above sea level (m)",
             "firmware": "Autopilot firmware", "battery_j": "Battery per sortie (J)",
             "reserve": "Reserve (share of the battery)", "bases": "Bases (X,Y;X,Y)",
             "uavs": "Number of UAVs", "swap_s": "Battery swap time (s)",
             "objective": "Objective with sorties", "margin_m": "Position margin (m)"},
    "range": {"altitude": "Flight altitude (m)", "start": "Take-off point",
              "end": "Landing point", "closed": "Closed tour (back to the start)",
              "crs": "Projected CRS (EPSG code)", "snr_db": "Target SNR (dB)",
              "weight": "Weight of the sensors' energy (\u03bb)",
              "sensor_term": "Sensors' energy counted", "data_bits": "Data per sensor (bits)",
              "eta": "Path-loss exponent", "bandwidth": "Signal bandwidth (Hz)",
              "p_max_dbm": "Sensor maximum power (dBm)", "e_max": "UAV battery energy (J)",
              "d_max": "UAV range on a battery (m)", "uav_model": "UAV energy model",
              "speed_mps": "Cruise speed (m/s)", "speed_kmh": "Cruise speed (km/h, deprecated)",
              "method": "Method", "candidates": "Candidate points per boundary",
              "iterations": "Iterations per range", "grid": "Coarse grid (ranges)",
              "seed": "Random seed"},
}
_SHOWN: dict[str, dict[str, Any]] = {
    "plan": {"speed_mps": round(_SCENARIO.uav.speed_mps, 2), "data_bits": _SCENARIO.radio.bits,
             "battery_j": _SCENARIO.uav.e_max_j, "time_limit": 10.0},
    "range": {"snr_db": _SCENARIO.radio.snr_target_db, "weight": _SCENARIO.cost.lam,
              "data_bits": _SCENARIO.radio.bits, "eta": _SCENARIO.radio.eta,
              "bandwidth": _SCENARIO.radio.bandwidth_hz, "p_max_dbm": _SCENARIO.radio.p_max_dbm,
              "e_max": _SCENARIO.uav.e_max_j, "d_max": _SCENARIO.uav.d_max_m,
              "speed_mps": round(_SCENARIO.uav.speed_mps, 2)},
}
FIELDS = {cmd: tuple(dataclasses.replace(f, label=_LABELS[cmd].get(f.name, f.label),
                                         shown=_SHOWN[cmd].get(f.name, f.shown))
                     for f in fs) for cmd, fs in FIELDS.items()}
#: range-job fields -> (scenario table, key)
_SCENARIO_KEYS = {"snr_db": ("radio", "snr_target_db"), "data_bits": ("radio", "bits"),
                  "eta": ("radio", "eta"), "bandwidth": ("radio", "bandwidth_hz"),
                  "p_max_dbm": ("radio", "p_max_dbm"), "e_max": ("uav", "e_max_j"),
                  "d_max": ("uav", "d_max_m"), "uav_model": ("uav", "model"),
                  "weight": ("cost", "lam"),
                  "sensor_term": ("cost", "sensor_term")}

#: options of a plan a continuation may change (``dronemule replan``'s); the others are the
#: old plan's
OVERRIDES = ("bases", "uavs", "battery_j", "reserve", "swap_s", "objective", "margin_m",
             "seed", "channels", "firmware")
#: the fields of ``POST /api/plans/{id}/continue``: what was done, the budget and the
#: overrides (no default: a field left empty keeps the old plan's value)
CONTINUE_FIELDS: tuple[Field, ...] = (
    Field("flown", "text", "sorties flown whole, e.g. u1s1,u1s2 (a plan without sorties: "
          "u1s1)", metavar="LIST", label="Sorties flown whole"),
    Field("reached", "text", "waypoints reached, SORTIE:WP (its index in that sortie's path, "
          "0 the base), comma or newline separated, e.g. u1s3:9", metavar="SORTIE:WP",
          label="Waypoints reached"),
    Field("collected", "text", "ids of the sensors whose data arrived, one a line or comma "
          "separated", metavar="IDS", label="Sensors collected (ids)"),
    *(dataclasses.replace(f, default=None) for f in FIELDS["plan"]
      if f.name in ("time_limit", "max_iterations", *OVERRIDES)),
)
#: web command -> fields and the command-line sub-command named in error messages
_FORMS: dict[str, tuple[tuple[Field, ...], str]] = {
    **{k: (FIELDS[k], v) for k, v in COMMANDS.items()}, "continue": (CONTINUE_FIELDS, "replan")}


def options(command: str) -> list[dict[str, Any]]:
    """The fields a web form may send for ``command``, for the page to render (not the
    deprecated ones, still accepted)."""
    return [f.to_api() for f in FIELDS[command] if not f.hidden]


def _usage(command: str, f: Field, message: str) -> InputError:
    """The command line's usage error for option ``f``."""
    shown = "/".join((f.option, *f.aliases))
    return InputError(f"dronemule {_FORMS[command][1]}: argument {shown}: {message} (see --help)")


def _value(command: str, f: Field, value: str) -> Any:
    if f.kind == "flag":
        if value.lower() in _TRUE:
            return True
        if value.lower() in _FALSE:
            return False
        raise InputError(f"{f.option} is a switch: expected true or false, got {value[:40]!r}",
                         field=f.name)
    if f.kind in ("float", "int"):
        try:
            return float(value) if f.kind == "float" else int(value)
        except ValueError:
            raise _usage(command, f, f"invalid {f.kind} value: {value!r}") from None
    if f.kind == "choice":
        if value not in (f.choices or ()):
            listed = ", ".join(map(repr, f.choices or ()))
            raise _usage(command, f, f"invalid choice: {value!r} (choose from {listed})")
    if f.kind == "points" and not _POINT_LIST.match(value):
        raise InputError(f"{f.option}: expected points 'A,B;A,B' (a file cannot be named "
                         f"here), got {value[:40]!r}", field=f.name)
    return value


def convert(command: str, fields: Mapping[str, str]) -> dict[str, Any]:
    """Every field of ``command`` with its typed value: the posted one, else its default.

    Empty values are left out, so the default applies; an unknown field, one given twice
    (also under another spelling), a bad number or choice, or a switch that is not
    true/false is an InputError.
    """
    all_fields, cli = _FORMS[command]
    known = {f.name: f for f in all_fields}
    # the command line's other long spellings (speed for speed_mps), as before
    known.update({a[2:].replace("-", "_"): f for f in all_fields for a in f.aliases
                  if a.startswith("--")})
    values = {f.name: f.default for f in all_fields}
    seen: set[str] = set()
    for name, raw in fields.items():
        f = known.get(name)
        if f is None:
            raise InputError(f"unknown field '{name}' for {cli}",
                             field=str(name)[:60])
        if f.name in seen:
            raise InputError("given twice", field=f.name)
        seen.add(f.name)
        value = str(raw).strip()
        if value != "":
            values[f.name] = _value(command, f, value)
    return values


def _point(text: str | None, name: str) -> list[float] | None:
    """``"A,B"`` to two finite numbers, with the command line's messages."""
    pt = parse_point(text, name)
    return None if pt is None else [pt[0], pt[1]]


def _positive(name: str, value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise InputError(f"--{name} must be a finite number > 0, got {value}", field=name)


def job_spec(command: str, values: Mapping[str, Any], stored: Path, display: str,
             out: Path) -> tuple[dict[str, Any], list[str]]:
    """The job spec of converted form ``values`` (see :func:`convert`), checked as the
    command line checks its options: the sensors are read and the options built here.

    Returns the spec and the notes to show with the job. InputError (with the upload's name
    in place of the stored path) for bad input.
    """
    try:
        return _plan_spec(values, stored, display, out) if command == "plan" else \
            _range_spec(values, stored, display, out)
    except InputError as exc:
        raise InputError(public_message(str(exc), stored, display)) from None


def _base_spec(command: str, values: Mapping[str, Any], stored: Path, display: str,
               out: Path, range_m: float | None) -> dict[str, Any]:
    return {"kind": command, "sensors": str(stored), "display": display, "output": str(out),
            "deployment": {"range_m": range_m, "altitude": values["altitude"],
                           "start": _point(values["start"], "start"),
                           "end": _point(values["end"], "end"),
                           "closed": bool(values["closed"]), "crs": values["crs"]}}


def _plan_spec(values: Mapping[str, Any], stored: Path, display: str,
               out: Path) -> tuple[dict[str, Any], list[str]]:
    from ..io.bases import parse_point_list
    from ..mission.export import parse_export_list
    from ..mission.mission import check_exportable
    from ..mission.planner import fleet_of

    formats = parse_export_list(values["export"]) if values["export"] else []
    spec = _base_spec("plan", values, stored, display, out, values["range"])
    dep = deployment_of(spec)
    opts = {name: values[name] for name in _PLAN_DEFAULTS if name in values}
    if opts.get("bases") is not None:
        opts["bases"] = parse_point_list(opts["bases"], geographic=dep.geographic)
    options = PlanOptions(**opts)
    _positive("time-limit", values["time_limit"])
    if values["max_iterations"] is not None and values["max_iterations"] < 0:
        raise InputError("--max-iterations must be >= 0", field="max-iterations")
    check_exportable(dep, formats)
    fleet_of(dep, options)   # the bases in the plane (InputError for a bad one)
    notes = []
    if not formats and dep.geographic:   # geographic input gets every export
        if dep.problem.altitude > 0:
            formats = parse_export_list("all")
        else:
            notes.append("no flight-plan exports: they need a flight altitude above 0 m")
    spec.update(options=options_spec(options), export=formats,
                budget={"seconds": values["time_limit"],
                        "iterations": values["max_iterations"]})
    options_of(spec)   # what the worker will build
    return spec, notes


def _range_spec(values: Mapping[str, Any], stored: Path, display: str,
                out: Path) -> tuple[dict[str, Any], list[str]]:
    _positive("iterations", values["iterations"])
    _positive("grid", values["grid"])
    overrides: dict[str, dict[str, Any]] = {"radio": {}, "uav": {}, "cost": {}}
    for name, (table, key) in _SCENARIO_KEYS.items():
        if values[name] is not None:
            overrides[table][key] = values[name]
    mps, kmh = values["speed_mps"], values["speed_kmh"]
    if mps is not None and kmh is not None:
        raise InputError("give speed_mps or the deprecated speed_kmh, not both",
                         field="speed_mps")
    _positive("speed-mps", mps)
    _positive("speed-kmh", kmh)
    notes = []
    if kmh is not None:
        notes.append(f"speed_kmh is deprecated: use speed_mps (m/s; {kmh:g} km/h = "
                     f"{kmh / 3.6:.4g} m/s)")
    if mps is not None or kmh is not None:
        overrides["uav"]["speed_kmh"] = float(kmh) if kmh is not None else 3.6 * float(mps)
    scenario_of(overrides)
    # ranges are swept, so the file's own ranges are placeholders (altitude is the minimum)
    spec = _base_spec("range", values, stored, display, out, max(values["altitude"], 0.0))
    deployment_of(spec)
    spec.update(scenario=overrides, method=values["method"], candidates=values["candidates"],
                iterations=values["iterations"], grid=values["grid"], seed=values["seed"])
    return spec, notes


def parse_list(text: str | None) -> list[str]:
    """Items of a list given one a line or comma separated (blank items and ``#`` comment
    lines left out)."""
    out: list[str] = []
    for line in str(text or "").splitlines():
        if line.strip().startswith("#"):
            continue
        out += [t.strip() for t in line.split(",") if t.strip()]
    return out


def continue_spec(old: Mapping[str, Any], doc: Mapping[str, Any], values: Mapping[str, Any],
                  stored: Path, plan: Path, out: Path) -> tuple[dict[str, Any], list[str]]:
    """The spec of a job that plans what is left of plan ``doc`` (the ``plan.json`` of the
    job of spec ``old``), from converted ``continue`` form ``values`` (see :func:`convert`):
    the deployment as the old job built it (from ``stored``, a copy of its upload), the
    sorties, waypoints and ids checked against the plan, the options the old plan's with the
    overrides (as :func:`~dronemule.mission.replan.replan` makes them). ``plan`` is the copy
    of ``doc`` the worker reads. InputError (the upload's name, never a path) for bad input.
    """
    display = str(old["display"])
    try:
        return _continue_spec(old, doc, values, stored, plan, out)
    except InputError as exc:
        raise InputError(public_message(str(exc), stored, display)) from None


def _continue_spec(old: Mapping[str, Any], doc: Mapping[str, Any], values: Mapping[str, Any],
                   stored: Path, plan: Path, out: Path) -> tuple[dict[str, Any], list[str]]:
    from ..io.bases import parse_point_list
    from ..mission.planner import fleet_of
    from ..mission.replan import collected_ids
    from .spec import plan_deployment

    spec: dict[str, Any] = {k: v for k, v in old.items() if k != "continue"}
    spec.update(kind="plan", sensors=str(stored), output=str(out))
    dep = plan_deployment(spec, doc)
    work = {"flown": parse_list(values["flown"]), "reached": parse_list(values["reached"]),
            "collected": parse_list(values["collected"])}
    done = collected_ids(doc, **work)
    overrides = {k: values[k] for k in OVERRIDES if values[k] is not None}
    if "bases" in overrides:
        overrides["bases"] = parse_point_list(overrides["bases"], geographic=dep.geographic)
    options = PlanOptions.from_dict(doc["parameters"].get("options") or old["options"],
                                    **overrides)
    _positive("time-limit", values["time_limit"])
    if values["max_iterations"] is not None and values["max_iterations"] < 0:
        raise InputError("--max-iterations must be >= 0", field="max-iterations")
    fleet_of(dep, options)   # the bases in the plane (InputError for a bad one)
    spec.update(options=options_spec(options),
                budget={"seconds": values["time_limit"],
                        "iterations": values["max_iterations"]})
    spec["continue"] = {"plan": str(plan), **work}
    options_of(spec)   # what the worker will build
    left = len(doc["sensors"]) - len(done)
    notes = [f"continues the plan: {len(done)} of {len(doc['sensors'])} sensors collected, "
             f"{left} left" + (" (nothing is left to collect)" if not left else "")]
    return spec, notes


_CTRL = re.compile(r"[\x00-\x1f\x7f]")


def safe_display_name(filename: str | None) -> str:
    """The upload's base name for messages (text only; never used as a path)."""
    base = PurePath(str(filename or "").replace("\\", "/")).name
    base = _CTRL.sub("", base).strip()[:120]
    return base or "sensors"


def upload_suffix(display: str) -> str:
    """One of :data:`SUFFIXES` for the stored copy, or the loader's unknown-file-type error."""
    suf = PurePath(display).suffix.lower()
    if suf in SUFFIXES:
        return SUFFIXES[SUFFIXES.index(suf)]
    raise InputError(f"unknown file type '{suf or '(none)'}': expected .csv, .geojson, .json "
                     "or .cetsp", file=display)


_KINDS = {".cetsp": "cetsp", ".geojson": "geojson", ".json": "geojson"}


def _file_kind(path: Path) -> str:
    """``cetsp``, ``geojson``, or the CSV's kind (``metric`` or geographic)."""
    from ..io.sensors_csv import csv_kind

    return _KINDS.get(path.suffix.lower()) or csv_kind(path)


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
