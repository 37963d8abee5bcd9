"""Interactive plan map: one self-contained ``plan.html`` (Leaflet inlined) from ``plan.json``.

:func:`map_data` turns a plan document into the plain data the map draws (positions in
Leaflet's ``[lat, lng]`` order: degrees for geographic plans, ``[y, x]`` metres otherwise),
and :func:`plan_html` wraps it with the vendored Leaflet and ``plan_map.js``, the drawing code
that ``dronemule serve`` uses too. Every string from the input travels as JSON data and is
put on the page as text, never as markup.

A plan's ``airspace`` (``{"buffer_m", "no_fly": [{"name", "polygon"}], "fence": {"name",
"polygon"} | null}``, polygons as ``[lat, lon]`` vertices) becomes red no-fly polygons (their
names as tooltips) and the fence as a dashed outline, in a layer of their own.

A terrain-aware plan's ``terrain`` (``{"dem", "home_amsl_m", "min_clearance_m",
"least_clearance_m", "profiles": [{"label", "s_m", "ground_amsl_m", "alt_amsl_m",
"windows": [[s0_m, s1_m, id], ...]}]}``, one profile per flight) becomes a profile chart
under the map (an SVG that ``plan_map.js`` draws: ground, flight altitude, the required
clearance, the upload windows, the least clearance), which the legend shows and hides; the
summary names the DEM and the least clearance. A plan without it gets the page it had.
"""

from __future__ import annotations

import base64
import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "ASSETS",
    "asset_text",
    "json_for_script",
    "map_data",
    "plan_html",
    "write_plan_html",
]

_HERE = Path(__file__).resolve().parent
#: files the map needs, by the name ``dronemule serve`` publishes them under
ASSETS = {
    "leaflet.js": _HERE / "vendor" / "leaflet" / "leaflet.js",
    "leaflet.css": _HERE / "vendor" / "leaflet" / "leaflet.css",
    "plan_map.js": _HERE / "plan_map.js",
    "plan_map.css": _HERE / "plan_map.css",
}
#: tile server of the geographic background (the page falls back to a plain one offline)
TILE_ORIGIN = "https://tile.openstreetmap.org"


def asset_text(name: str) -> str:
    """Text of one of the :data:`ASSETS`, without a source-map comment."""
    text = ASSETS[name].read_text(encoding="utf-8")
    # a source map that is not shipped would only make the browser ask for it
    return "\n".join(ln for ln in text.splitlines()
                     if not ln.startswith(("//# sourceMappingURL=", "/*# sourceMappingURL=")))


def json_for_script(data: Any) -> str:
    """JSON that is safe inside ``<script type="application/json">``.

    ``<``, ``>`` and ``&`` become ``\\u003c`` etc. (so neither ``</script>`` nor ``<!--`` can
    end or alter the block), as do U+2028/U+2029; ``JSON.parse`` gives the same values back.
    """
    text = json.dumps(data, allow_nan=False, ensure_ascii=False, separators=(",", ":"))
    for ch, esc in (("<", "\\u003c"), (">", "\\u003e"), ("&", "\\u0026"),
                    ("\u2028", "\\u2028"), ("\u2029", "\\u2029")):
        text = text.replace(ch, esc)
    return text


# --------------------------------------------------------------------------- data


def _num(v: Any) -> float | None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    f = float(v)
    return f if math.isfinite(f) else None


def _pair(v: Any) -> tuple[float, float] | None:
    if not isinstance(v, Sequence) or isinstance(v, (str, bytes)) or len(v) != 2:
        return None
    a, b = _num(v[0]), _num(v[1])
    return None if a is None or b is None else (a, b)


def _table(doc: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    """``doc[key]`` when it is a mapping, else an empty one."""
    v = doc.get(key)
    return v if isinstance(v, Mapping) else {}


def _pairs(v: Any) -> list[tuple[float, float]]:
    if not isinstance(v, Sequence) or isinstance(v, (str, bytes)):
        return []
    out = [_pair(p) for p in v]
    return [p for p in out if p is not None] if all(p is not None for p in out) else []


def _fmt_m(m: float) -> str:
    return f"{m / 1000:,.3f} km" if abs(m) >= 1000 else f"{m:,.1f} m"


def _fmt_s(s: float) -> str:
    s = float(s)
    if s < 60:
        return f"{s:.1f} s"
    h, rem = divmod(int(round(s)), 3600)
    mnt, sec = divmod(rem, 60)
    return f"{h} h {mnt:02d} min {sec:02d} s" if h else f"{mnt} min {sec:02d} s"


def _energy_total(e: Any) -> float | None:
    if isinstance(e, Mapping):
        return _num(e.get("total"))
    return _num(e)


def _fmt_energy(e: Any) -> str | None:
    tot = _energy_total(e)
    if tot is None:
        return None
    txt = f"{tot:,.0f} J"
    if isinstance(e, Mapping):
        parts = [f"{k} {v:,.0f} J" for k, v in e.items() if k != "total" and _num(v) is not None]
        if parts:
            txt += " (" + ", ".join(parts) + ")"
    return txt


def _leg_distance(p: tuple[float, float], a: tuple[float, float],
                  b: tuple[float, float]) -> float:
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    L2 = dx * dx + dy * dy
    t = 0.0 if L2 <= 0 else min(1.0, max(0.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / L2))
    return math.hypot(p[0] - ax - t * dx, p[1] - ay - t * dy)


def _serving_vertex(path: list[tuple[float, float]], centre: tuple[float, float],
                    segment: Any, served_at: Any) -> int | None:
    """Vertex that serves a sensor: the nearer end of its serving leg (as the exports do)."""
    if len(path) < 2:
        return 0 if path else None
    k = None
    seg = _num(segment)
    if seg is not None and float(seg).is_integer():
        if seg < 0:
            return None
        if seg < len(path) - 1:
            k = int(seg)
    if k is None:
        at = _pair(served_at) or centre
        k = min(range(len(path) - 1), key=lambda i: _leg_distance(at, path[i], path[i + 1]))
    a, b = path[k], path[k + 1]
    da = math.hypot(a[0] - centre[0], a[1] - centre[1])
    db = math.hypot(b[0] - centre[0], b[1] - centre[1])
    return k if da < db else k + 1


def _to_latlon(crs: Any, xy: list[tuple[float, float]]) -> list[tuple[float, float]] | None:
    """Project metric points back to degrees with the plan's CRS (for sorties without
    ``path_latlon``); None when that is not possible."""
    if not xy or not isinstance(crs, str):
        return None
    try:
        from pyproj import Transformer

        tr = Transformer.from_crs(crs, "EPSG:4326", always_xy=True)
        lon, lat = tr.transform([p[0] for p in xy], [p[1] for p in xy])
    except Exception:  # noqa: BLE001 - an unusable CRS only loses the sortie's drawing
        return None
    out = [(float(a), float(b)) for a, b in zip(lat, lon)]
    return out if all(math.isfinite(a) and math.isfinite(b) for a, b in out) else None


def _tracks(doc: Mapping[str, Any], geographic: bool) -> list[dict[str, Any]]:
    """Flights to draw: one per sortie when the plan has ``sorties``, else the path."""
    out: list[dict[str, Any]] = []
    sorties = doc.get("sorties")
    if isinstance(sorties, Sequence) and not isinstance(sorties, (str, bytes)) and sorties:
        for j, s in enumerate(sorties):
            if not isinstance(s, Mapping):
                continue
            xy = _pairs(s.get("path"))
            ll = _pairs(s.get("path_latlon")) if geographic else None
            if geographic and not ll:
                ll = _to_latlon(doc.get("crs"), xy)
            if not xy or (geographic and not ll):
                continue
            uav = s.get("uav", 1)
            idx = s.get("index", j + 1)
            ids = s.get("sensors")
            # a ferry flight (no sensor) moves the UAV between bases
            ferry = isinstance(ids, Sequence) and not isinstance(ids, str) and not ids
            out.append({"label": f"UAV {uav}, sortie {idx}" + (", ferry (no sensor)"
                                                               if ferry else ""),
                        "uav": str(uav), "xy": xy,
                        "ll": ll, "holds": s.get("holds_s"), "schedule": s.get("schedule"),
                        "ids": None if not isinstance(ids, Sequence) else
                        {str(v) for v in ids}, "own_segments": False,
                        "length_m": _num(s.get("length_m")),
                        "duration_s": _num(s.get("duration_s")),
                        "energy": s.get("energy_j")})
        if out:
            return out
    xy = _pairs(doc.get("path"))
    ll = _pairs(doc.get("path_latlon")) if geographic else None
    out.append({"label": "flight path", "uav": "1", "xy": xy, "ll": ll,
                "holds": doc.get("holds_s"), "schedule": doc.get("schedule"), "ids": None,
                "own_segments": True, "length_m": _num(doc.get("length_m")),
                "duration_s": _num(doc.get("duration_s")), "energy": doc.get("energy_j")})
    return out


def _from_latlon(crs: Any, ll: list[tuple[float, float]]) -> list[tuple[float, float]] | None:
    """Degrees ``(lat, lon)`` to the plan's metric ``(x, y)`` (for a metric map of a plan
    whose airspace is in degrees); None when that is not possible."""
    if not ll or not isinstance(crs, str):
        return None
    try:
        from pyproj import Transformer

        tr = Transformer.from_crs("EPSG:4326", crs, always_xy=True)
        x, y = tr.transform([p[1] for p in ll], [p[0] for p in ll])
    except Exception:  # noqa: BLE001 - an unusable CRS only loses the area's drawing
        return None
    out = [(float(a), float(b)) for a, b in zip(x, y)]
    return out if all(math.isfinite(a) and math.isfinite(b) for a, b in out) else None


def _area(doc: Mapping[str, Any], a: Any, geographic: bool,
          default_name: str) -> dict[str, Any] | None:
    """One airspace polygon as map data (``pos`` list in Leaflet's order), or None when it
    cannot be drawn: ``polygon`` is ``[lat, lon]`` vertices; a metric map uses
    ``polygon_xy`` (``[x, y]`` metres) when given, else projects ``polygon`` with the plan's
    CRS."""
    if not isinstance(a, Mapping):
        return None
    ll = [p for p in _pairs(a.get("polygon")) if -90 <= p[0] <= 90 and -180 <= p[1] <= 180]
    if len(ll) != len(_pairs(a.get("polygon"))):
        ll = []
    if geographic:
        pts = ll
    else:
        xy = _pairs(a.get("polygon_xy")) or _from_latlon(doc.get("crs"), ll) or []
        pts = [(y, x) for x, y in xy]
    if len(pts) < 3:
        return None
    name = a.get("name")
    return {"name": str(name) if name not in (None, "") else default_name,
            "points": [[p[0], p[1]] for p in pts]}


def _airspace(doc: Mapping[str, Any], geographic: bool) -> dict[str, Any] | None:
    """The plan's no-fly areas and fence as map data, or None when it has neither."""
    air = doc.get("airspace")
    if not isinstance(air, Mapping):
        return None
    raw = air.get("no_fly")
    raw = raw if isinstance(raw, Sequence) and not isinstance(raw, (str, bytes)) else []
    no_fly = [a for a in (_area(doc, v, geographic, f"no-fly zone {k + 1}")
                          for k, v in enumerate(raw)) if a is not None]
    fence = _area(doc, air.get("fence"), geographic, "fence")
    if not no_fly and fence is None:
        return None
    return {"buffer_m": _num(air.get("buffer_m")), "no_fly": no_fly, "fence": fence}


def _numbers(v: Any) -> list[float] | None:
    """A list of finite numbers, or None when ``v`` is not one."""
    if not isinstance(v, Sequence) or isinstance(v, (str, bytes)):
        return None
    out = [_num(x) for x in v]
    return None if any(x is None for x in out) else [float(x) for x in out if x is not None]


def _profile(p: Any, k: int) -> dict[str, Any] | None:
    """One flight's terrain profile as map data, or None when it cannot be drawn (arrays of
    different lengths or shorter than 2, a value that is not a finite number, a distance
    that decreases)."""
    if not isinstance(p, Mapping):
        return None
    s, g, a = (_numbers(p.get(k2)) for k2 in ("s_m", "ground_amsl_m", "alt_amsl_m"))
    if s is None or g is None or a is None or not (len(s) == len(g) == len(a) >= 2):
        return None
    if any(s1 < s0 for s0, s1 in zip(s, s[1:])):
        return None
    windows = []
    raw = p.get("windows")
    for w in raw if isinstance(raw, Sequence) and not isinstance(raw, (str, bytes)) else []:
        if isinstance(w, Sequence) and not isinstance(w, (str, bytes)) and len(w) == 3:
            s0, s1 = _num(w[0]), _num(w[1])
            if s0 is not None and s1 is not None:
                windows.append([min(s0, s1), max(s0, s1), str(w[2])])
    label = p.get("label")
    return {"label": str(label) if label not in (None, "") else f"flight {k + 1}",
            "s_m": s, "ground_amsl_m": g, "alt_amsl_m": a, "windows": windows}


def _terrain(doc: Mapping[str, Any]) -> dict[str, Any] | None:
    """The plan's ``terrain`` as map data (the profiles that can be drawn), or None when the
    plan has none."""
    t = doc.get("terrain")
    if not isinstance(t, Mapping):
        return None
    raw = t.get("profiles")
    raw = raw if isinstance(raw, Sequence) and not isinstance(raw, (str, bytes)) else []
    profiles = [q for q in (_profile(p, k) for k, p in enumerate(raw)) if q is not None]
    dem = t.get("dem")
    return {"dem": None if dem in (None, "") else str(dem),
            "home_amsl_m": _num(t.get("home_amsl_m")),
            "min_clearance_m": _num(t.get("min_clearance_m")),
            "least_clearance_m": _num(t.get("least_clearance_m")), "profiles": profiles}


def _is_served(s: Mapping[str, Any]) -> bool:
    """A sensor is served unless its segment is negative or its ``served_at`` is null."""
    seg = _num(s.get("segment"))
    if seg is not None and seg < 0:
        return False
    return not ("served_at" in s and s["served_at"] is None and s.get("segment") is None)


def _is_geographic(doc: Mapping[str, Any]) -> bool:
    sensors = doc.get("sensors") or []
    return bool(_pairs(doc.get("path_latlon"))) and all(
        isinstance(s, Mapping) and _num(s.get("lat")) is not None
        and _num(s.get("lon")) is not None for s in sensors)


def map_data(doc: Mapping[str, Any], title: str | None = None,
             geographic: bool | None = None) -> dict[str, Any]:
    """The plain data ``plan_map.js`` draws, from a ``plan.json`` document.

    Optional fields (``holds_s``, ``schedule``, ``duration_s``, ``energy_j``, ``sorties``,
    ``speed_mps``, ``channels``, per-sensor ``data_bits``, ``airspace``, ``terrain``) are
    used when present.
    ``geographic`` overrides the detection (lat/lon on every sensor and ``path_latlon``).
    """
    if not isinstance(doc, Mapping):
        raise TypeError("plan document must be a mapping")
    if geographic is None:
        geographic = _is_geographic(doc)
    params = _table(doc, "parameters")
    h = _num(params.get("altitude_m")) or 0.0
    default_bits = _num(params.get("data_bits"))

    def pos(xy: tuple[float, float],
            ll: tuple[float | None, float | None] | None) -> list[float | None]:
        return [ll[0], ll[1]] if geographic and ll else [xy[1], xy[0]]

    tracks = _tracks(doc, geographic)
    windows: dict[str, dict[str, Any]] = {}
    for src in [doc.get("schedule")] + [t["schedule"] for t in tracks]:
        if isinstance(src, Sequence) and not isinstance(src, (str, bytes)):
            for w in src:
                if isinstance(w, Mapping) and "id" in w:
                    windows.setdefault(str(w["id"]), dict(w))

    raw = [s for s in (doc.get("sensors") or []) if isinstance(s, Mapping)]
    sensors: list[dict[str, Any]] = []
    serves: list[dict[int, list[str]]] = [{} for _ in tracks]
    for j, s in enumerate(raw):
        sid = str(s.get("id", j))
        c = (_num(s.get("x")) or 0.0, _num(s.get("y")) or 0.0)
        r = _num(s.get("range_m"))
        rho = math.sqrt(max(r * r - h * h, 0.0)) if r is not None else None
        served = _is_served(s)
        wp = None
        if served:
            cand = [t for t in range(len(tracks)) if tracks[t]["ids"] is not None
                    and sid in tracks[t]["ids"]]
            if not cand:
                cand = [0] if tracks[0]["own_segments"] else list(range(len(tracks)))
            best = None
            for t in cand:
                tr = tracks[t]
                v = _serving_vertex(tr["xy"], c, s.get("segment") if tr["own_segments"]
                                    else None, s.get("served_at") if tr["own_segments"]
                                    else None)
                if v is None:
                    continue
                d = math.hypot(tr["xy"][v][0] - c[0], tr["xy"][v][1] - c[1])
                if best is None or d < best[0]:
                    best = (d, t, v)
            if best is not None:
                _, t, v = best
                serves[t].setdefault(v, []).append(sid)
                n_pts = len(tracks[t]["xy"])
                role = "start" if v == 0 else "end" if v == n_pts - 1 else "waypoint"
                wp = {"track": t, "seq": v, "role": role, "label": tracks[t]["label"]}
        bits = _num(s.get("data_bits"))
        win = windows.get(sid)
        sensors.append({
            "id": sid,
            "pos": pos(c, (_num(s.get("lat")), _num(s.get("lon")))
                       if geographic else None),
            "range_m": r, "radius_m": rho,
            "data_bits": bits if bits is not None else default_bits,
            "served": bool(served), "waypoint": wp,
            "window": None if win is None else {
                "t_start_s": _num(win.get("t_start_s")), "t_end_s": _num(win.get("t_end_s")),
                "channel": win.get("channel") if _num(win.get("channel")) is not None
                else None},
            "a1_ok": (s.get("a1") or {}).get("ok") if isinstance(s.get("a1"), Mapping)
            else None,
        })

    out_tracks = []
    for t, tr in enumerate(tracks):
        pts = tr["xy"]
        ll = tr["ll"] or [None] * len(pts)
        holds = tr["holds"] if isinstance(tr["holds"], Sequence) and \
            not isinstance(tr["holds"], (str, bytes)) and len(tr["holds"]) == len(pts) else None
        wps = []
        for i in range(1, len(pts) - 1):
            wps.append({"seq": i, "pos": pos(pts[i], ll[i]),
                        "hold_s": _num(holds[i]) if holds else None,
                        "serves": serves[t].get(i, [])})
        ends = {}
        for name, i in (("start", 0), ("end", len(pts) - 1)):
            if pts:
                ends[name] = {"pos": pos(pts[i], ll[i]), "serves": serves[t].get(i, []),
                              "hold_s": _num(holds[i]) if holds else None}
        out_tracks.append({"label": tr["label"], "uav": tr["uav"],
                           "points": [pos(p, q) for p, q in zip(pts, ll)],
                           "waypoints": wps, **ends,
                           "length_m": tr["length_m"], "duration_s": tr["duration_s"],
                           "energy": _fmt_energy(tr["energy"])})

    airspace = _airspace(doc, geographic)
    terrain = _terrain(doc)
    return {"geographic": geographic, "title": title or _title(doc),
            "summary": _summary(doc, raw, tracks, airspace, terrain), "sensors": sensors,
            "tracks": out_tracks, "airspace": airspace, "terrain": terrain,
            "altitude_m": h, "tiles": {"url": TILE_ORIGIN + "/{z}/{x}/{y}.png",
                                        "max_zoom": 19}}


def _title(doc: Mapping[str, Any]) -> str:
    n = len(doc.get("sensors") or [])
    method = doc.get("method")
    return f"dronemule plan: {n} sensors" + (f", method {method}" if method else "")


def _clock(s: float) -> str:
    """Mission time as ``h:mm:ss``."""
    h, rem = divmod(int(round(s)), 3600)
    return f"{h}:{rem // 60:02d}:{rem % 60:02d}"


def _fmt_base(b: Any) -> str:
    """A base of the itinerary: lat, lon when known, else x, y metres."""
    if isinstance(b, Mapping):
        if isinstance(b.get("latlon"), list):
            return f"{float(b['latlon'][0]):.5f}, {float(b['latlon'][1]):.5f}"
        if isinstance(b.get("xy"), list):
            return f"{float(b['xy'][0]):,.0f}, {float(b['xy'][1]):,.0f} m"
    return "?"


def _summary(doc: Mapping[str, Any], sensors: list[Mapping[str, Any]],
             tracks: list[dict[str, Any]],
             airspace: Mapping[str, Any] | None = None,
             terrain: Mapping[str, Any] | None = None) -> list[list[str]]:
    rows: list[list[str]] = []
    params = _table(doc, "parameters")

    def add(label: str, value: Any) -> None:
        if value is not None and value != "":
            rows.append([label, str(value)])

    add("method", doc.get("method"))
    if _num(doc.get("length_m")) is not None:
        add("length", _fmt_m(float(doc["length_m"])))
    itinerary = doc.get("itinerary")
    if isinstance(itinerary, list) and _num(doc.get("makespan_s")) is not None:
        add("makespan", _fmt_s(float(doc["makespan_s"])))   # when the last UAV lands
    else:
        dur = _num(doc.get("duration_s"))
        if dur is None and len(tracks) > 1 and all(t["duration_s"] is not None
                                                   for t in tracks):
            dur = max(t["duration_s"] for t in tracks)  # sorties: the last landing
        if dur is not None:
            add("duration", _fmt_s(dur))
    add("energy", _fmt_energy(doc.get("energy_j")))
    share = _num(doc.get("battery_share"))
    if share is None:
        batt = _num(doc.get("battery_j")) or _num(params.get("battery_j"))
        tot = _energy_total(doc.get("energy_j"))
        if batt and tot is not None and len(tracks) == 1:
            share = tot / batt
    if share is not None:
        add("battery share", f"{100 * share:.1f}%")
    if _num(doc.get("speed_mps")) is not None:
        add("speed", f"{float(doc['speed_mps']):.2f} m/s")
    if _num(doc.get("channels")) is not None:
        add("channels", f"{int(doc['channels'])}")
    if len(tracks) > 1 or doc.get("sorties"):
        add("sorties", len(tracks))
        add("UAVs", len({t["uav"] for t in tracks}))
    for u in itinerary if isinstance(itinerary, list) else []:
        legs = ", ".join(f"s{s['index']} {_clock(float(s['t_takeoff_s']))}-"
                         f"{_clock(float(s['t_land_s']))} "
                         f"({100 * float(s['battery_share']):.0f}% battery)"
                         for s in u.get("sorties", []) if isinstance(s, Mapping))
        add(f"UAV {u.get('uav')}", f"from {_fmt_base(u.get('base_start'))}: {legs}")
    n = len(sensors)
    got = sum(1 for s in sensors if _is_served(s))
    add("sensors collected", f"{got} of {n}")
    nwp = sum(max(len(t["xy"]) - 2, 0) for t in tracks)
    add("waypoints", nwp)
    if _num(doc.get("a1_flagged")) is not None and doc["a1_flagged"] and \
            not params.get("upload_aware"):   # the A1 report is the ideal-upload plan's
        add("A1 short", f"{int(doc['a1_flagged'])} sensors")
    if _num(params.get("altitude_m")):
        add("altitude", f"{float(params['altitude_m']):g} m")
    if airspace:
        buf = airspace.get("buffer_m")
        if airspace["no_fly"]:
            add("no-fly zones", f"{len(airspace['no_fly'])}"
                + (f" (buffer {buf:g} m)" if buf else ""))
        if airspace["fence"] is not None:
            add("fence", airspace["fence"]["name"])
    if terrain:
        add("terrain", terrain["dem"] or "DEM")
        if terrain["home_amsl_m"] is not None:
            add("home", f"{terrain['home_amsl_m']:,.1f} m AMSL")
        least, need = terrain["least_clearance_m"], terrain["min_clearance_m"]
        if least is not None:
            add("least clearance", f"{least:,.1f} m"
                + (f" (at least {need:g} m)" if need is not None else ""))
        elif need is not None:
            add("min. clearance", f"{need:g} m")
    stats = _table(doc, "stats")
    if _num(stats.get("seconds")) is not None:
        add("search time", f"{float(stats['seconds']):.1f} s"
            + (" (stopped)" if stats.get("interrupted") else ""))
    if doc.get("crs"):
        add("CRS", doc.get("crs"))
    return rows


# --------------------------------------------------------------------------- page

_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta http-equiv="Content-Security-Policy" content="{csp}">
<title>{title}</title>
<link rel="icon" href="data:,">
<style>
{leaflet_css}
{map_css}
html, body {{ height: 100%; margin: 0; }}
#map {{ position: absolute; inset: 0; }}
{profile_css}</style>
</head>
<body>
{profile_div}<div id="map"></div>
<script type="application/json" id="plan-data">{data}</script>
<script>{leaflet_js}</script>
<script>{map_js}</script>
<script>{boot_js}</script>
</body>
</html>
"""

_BOOT = ("DronemuleMap.draw(document.getElementById('map'), "
         "DronemuleMap.readData('plan-data'));")
#: the boot script of a page with a terrain profile: the chart goes into its own panel
_BOOT_PROFILE = ("DronemuleMap.draw(document.getElementById('map'), "
                 "DronemuleMap.readData('plan-data'), "
                 "{profile: document.getElementById('profile')});")
#: the panel under the map that holds the terrain profile (before the map: see plan_map.css)
_PROFILE_DIV = '<div id="profile" class="dm-profile-panel"></div>\n'
#: the map ends where the shown profile panel begins (the panel's height: plan_map.css)
_PROFILE_CSS = "#profile:not(.dm-hidden) ~ #map { bottom: 230px; }\n"


def _sha256(text: str) -> str:
    return "'sha256-" + base64.b64encode(hashlib.sha256(text.encode("utf-8")).digest()).decode() \
        + "'"


def plan_html(doc: Mapping[str, Any], title: str | None = None) -> str:
    """One self-contained HTML page (Leaflet inlined, no network needed) showing the plan.

    Scripts run only by hash (Content-Security-Policy), so markup that made it into the page
    could not run code either; input strings are JSON data drawn as text.
    """
    import html as _html

    data = map_data(doc, title)
    with_profile = bool(data["terrain"] and data["terrain"]["profiles"])
    boot = _BOOT_PROFILE if with_profile else _BOOT
    leaflet_js = asset_text("leaflet.js")
    map_js = asset_text("plan_map.js")
    for name, text in (("leaflet.js", leaflet_js), ("plan_map.js", map_js)):
        if "</script" in text.lower() or "<!--" in text:
            raise ValueError(f"{name} cannot be inlined")  # never expected
    csp = ("default-src 'none'; script-src " + " ".join(_sha256(t) for t in
                                                        (leaflet_js, map_js, boot))
           + "; style-src 'unsafe-inline'; img-src data: " + TILE_ORIGIN
           + "; base-uri 'none'; form-action 'none'")
    return _PAGE.format(csp=csp, title=_html.escape(data["title"]),
                        leaflet_css=asset_text("leaflet.css"),
                        map_css=asset_text("plan_map.css"),
                        data=json_for_script(data), leaflet_js=leaflet_js, map_js=map_js,
                        boot_js=boot, profile_div=_PROFILE_DIV if with_profile else "",
                        profile_css=_PROFILE_CSS if with_profile else "")


def write_plan_html(doc: Mapping[str, Any], path: str | Path, title: str | None = None) -> Path:
    """Write ``plan.html`` atomically."""
    from ..io.atomic import atomic_write_text

    return atomic_write_text(path, plan_html(doc, title))
