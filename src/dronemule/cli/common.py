"""Options shared by the sub-commands: points, the deployment options and their loading,
value checks, warnings and the output folder (the plan document itself is
:meth:`dronemule.mission.mission.Mission.to_dict`)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..io.bases import parse_point


def add_deployment_args(p: argparse.ArgumentParser, *, need_range: bool = True) -> None:
    """Options that describe the deployment: sensors file, range, altitude, start, end."""
    p.add_argument("sensors", metavar="SENSORS",
                   help="sensors: CSV (id,x,y[,range_m] or id,lat,lon), GeoJSON, KML / KMZ "
                        "Placemarks or .cetsp")
    if need_range:
        p.add_argument("--range", type=float, default=None, metavar="M",
                       help="communication range in metres (a range_m column overrides it)")
    p.add_argument("--altitude", type=_altitude, default=0.0, metavar="M|auto",
                   help="UAV altitude above the take-off point (default 0; on flat ground "
                        "also above the sensors); auto (with --dem): the lowest constant "
                        "altitude clearing the ground by --min-clearance along every leg")
    p.add_argument("--start", default=None, metavar="X,Y",
                   help="take-off point: X,Y metres, or LAT,LON for geographic input")
    p.add_argument("--end", default=None, metavar="X,Y",
                   help="landing point (omitted: back to the start, a closed tour)")
    p.add_argument("--closed", action="store_true", help="closed tour that ends at the start")
    p.add_argument("--crs", default=None, metavar="EPSG:XXXX",
                   help="projected CRS for geographic input (default: UTM zone of the centre)")
    p.add_argument("--dem", default=None, metavar="FILE.tif",
                   help="elevation model (GeoTIFF, any CRS, metres AMSL): the ground of the "
                        "sensors without an elevation of their own (GeoJSON z, CSV "
                        "elevation_m), of home and the bases, and under every leg")
    p.add_argument("--sensor-height", type=float, default=0.0, metavar="M",
                   help="antennas above their ground (default 0)")
    p.add_argument("--no-fly", dest="no_fly", action="append", default=[], metavar="FILE",
                   help="no-fly zones: GeoJSON Polygon / MultiPolygon features or KML / KMZ "
                        "polygons (lon/lat; x/y metres for metric input); repeatable. Every "
                        "leg routes around them, keeping --zone-buffer from them")
    p.add_argument("--fence", default=None, metavar="FILE",
                   help="operating fence: one inclusion polygon (GeoJSON, KML or KMZ); every "
                        "leg stays inside it, and it must contain the start, end and bases")


def _altitude(text: str) -> float | str:
    """``--altitude``: metres, or ``auto``."""
    if text.strip().lower() == "auto":
        return "auto"
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected metres or auto, got {text!r}") from None


def altitude_of(args: argparse.Namespace) -> float | None:
    """The numeric ``--altitude``, None for ``auto`` (the planner chooses it)."""
    return None if args.altitude == "auto" else float(args.altitude)


def load_from_args(args: argparse.Namespace, range_m: float | None = None) -> Any:
    """Build the :class:`~dronemule.mission.deployment.Deployment` the options describe (its
    ``warnings`` are printed as ``warning:`` lines)."""
    from ..mission.deployment import load_deployment

    r = getattr(args, "range", None) if range_m is None else range_m
    dep = load_deployment(args.sensors, range_m=r, altitude=altitude_of(args),
                          start=parse_point(args.start, "start"),
                          end=parse_point(args.end, "end"), closed=args.closed, crs=args.crs,
                          no_fly=tuple(getattr(args, "no_fly", ()) or ()),
                          fence=getattr(args, "fence", None), dem=getattr(args, "dem", None),
                          sensor_height=float(getattr(args, "sensor_height", 0.0) or 0.0),
                          home_amsl=getattr(args, "home_amsl_m", None))
    for line in getattr(dep, "warnings", ()):
        warn(line)
    return dep


def positive(name: str, value: float | int | None, *, allow_zero: bool = False) -> None:
    """Reject a non-finite or non-positive option value."""
    if value is None:
        return
    ok = math.isfinite(value) and (value >= 0 if allow_zero else value > 0)
    if not ok:
        raise InputError(f"--{name} must be a finite number {'>=' if allow_zero else '>'} 0, "
                         f"got {value}", field=name)


def warn(msg: str) -> None:
    """One ``warning:`` line on stderr."""
    sys.stderr.write(f"warning: {msg}\n")


def check_output_dir(path: str | Path) -> Path:
    """Check, before any work, that the output folder can be made (nothing is created: the
    writers create it with the first file, so a failed run leaves no empty folder)."""
    import os

    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a folder", file=str(out), field="output")
    probe = out
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if probe.exists() and (not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK)):
        raise InputError("cannot create the output folder there (not a writable folder: "
                         f"{probe})", file=str(out), field="output")
    return out


def prepare_output_dir(path: str | Path) -> Path:
    """Create the output folder (or fail with a clear error before any work is done)."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a folder", file=str(out), field="output")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create the output folder: {exc.strerror}",
                         file=str(out), field="output") from None
    return out
