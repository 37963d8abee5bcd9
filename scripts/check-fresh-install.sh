#!/usr/bin/env bash
# Fresh-install check: a plain `pip install REPO` (no extras, no lock: what a user gets) into a
# new venv, then
#   0. every runtime dependency imports (pyvrp included: the sortie planner's VRP start);
#   1. `dronemule plan` of a GeoJSON deployment with `--export all` writes plan.json, plan.png,
#      plan.html (its vendored map assets are package data) and every export (QGC .plan,
#      .waypoints, .kml, .geojson, .csv), all readable; the first plan says once on stderr that
#      it compiles the numba kernels, a second plan (warm cache) does not;
#   2. `dronemule reproduce --quick --dask tcp://127.0.0.1:1` is one `error:` line naming
#      `pip install 'dronemule[dask]'`, exit 2 (Dask is an optional extra).
# Slow (an install and the first numba compile: several minutes), so a script, not a test;
# tests/test_packaging.py simulates the same plain install quickly.
# Usage: scripts/check-fresh-install.sh [REPO]   (default: this repository; KEEP=1 keeps the
# temporary folder). Prints each step; exits non-zero on the first failure.
set -euo pipefail
repo=$(cd "${1:-$(dirname "$0")/..}" && pwd)
work=$(mktemp -d "${TMPDIR:-/tmp}/dronemule-fresh.XXXXXX")
[ "${KEEP:-0}" = 1 ] || trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
PY="$work/venv/bin/python"

echo "== new venv in $work/venv; pip install $repo (no extras)"
python3 -m venv "$work/venv"
"$PY" -m pip install -q --upgrade pip
start=$(date +%s)
"$PY" -m pip install -q "$repo"
echo "   installed in $(( $(date +%s) - start )) s"
for mod in lxml shapely distributed dask fastkml pytest; do
    if "$PY" -c "import $mod" 2>/dev/null; then
        echo "   note: $mod is importable (pulled in by a default dependency)"
    fi
done
"$PY" -c "import numpy, scipy, numba, ortools, pyvrp, matplotlib, pyproj, tqdm, starlette, \
uvicorn, python_multipart" || fail "a runtime dependency does not import after a plain install"
echo "   runtime dependencies import (pyvrp $("$PY" -c "from importlib.metadata import version; print(version('pyvrp'))"))"

echo "== dronemule plan farm.geojson --export all"
cd "$work"
"$PY" - <<'EOF'
import json
pts = [(-38.150, 144.32), (-38.140, 144.35), (-38.120, 144.37), (-38.110, 144.40),
       (-38.135, 144.39), (-38.160, 144.36), (-38.125, 144.33)]
feats = [{"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat]},
          "properties": {"id": f"farm-{i}", **({"range_m": 900.0} if i % 3 == 0 else {})}}
         for i, (lat, lon) in enumerate(pts)]
open("farm.geojson", "w").write(json.dumps({"type": "FeatureCollection", "features": feats}))
EOF
start=$(date +%s)
"$work/venv/bin/dronemule" plan farm.geojson --range 600 --altitude 60 \
    --start -38.15,144.30 --end -38.10,144.42 --export all --output out 2> plan1.err \
    || { cat plan1.err >&2; fail "dronemule plan exited $?"; }
echo "   planned in $(( $(date +%s) - start )) s (first run compiles the numba kernels)"
note="note: compiling the numba kernels once"
[ "$(grep -c "^$note" plan1.err)" = 1 ] || { cat plan1.err >&2; fail "no single cold-cache note"; }
echo "   stderr: $(grep "^$note" plan1.err)"
"$work/venv/bin/dronemule" plan farm.geojson --range 600 --altitude 60 \
    --start -38.15,144.30 --end -38.10,144.42 --output out2 2> plan2.err \
    || { cat plan2.err >&2; fail "second dronemule plan exited $?"; }
! grep -q "^$note" plan2.err || fail "the note again with a warm cache"
echo "   second plan (warm cache): no note"
for f in plan.json plan.png plan.html plan.plan plan.waypoints plan.kml plan.geojson plan.csv; do
    [ -s "out/$f" ] || fail "out/$f missing or empty"
    echo "   out/$f: $(wc -c < "out/$f") bytes"
done
"$PY" - <<'EOF' || fail "an export does not read back"
import csv, json, xml.etree.ElementTree as ET
plan = json.load(open("out/plan.json"))
assert len(plan["sensors"]) == 7, plan["sensors"]
qgc = json.load(open("out/plan.plan"))
assert qgc["fileType"] == "Plan" and qgc["mission"]["items"]
gj = json.load(open("out/plan.geojson"))
assert gj["type"] == "FeatureCollection" and gj["features"]
kml = ET.parse("out/plan.kml").getroot()
assert kml.tag == "{http://www.opengis.net/kml/2.2}kml"
ns = {"k": "http://www.opengis.net/kml/2.2"}
assert len(kml.findall(".//k:Folder[k:name='Sensors']/k:Placemark", ns)) == 7
assert open("out/plan.waypoints").readline().startswith("QGC WPL 110")
assert "leaflet" in open("out/plan.html", encoding="utf-8").read().lower()
rows = list(csv.DictReader(open("out/plan.csv", newline="")))
assert len(rows) == len(plan["path"]), (len(rows), len(plan["path"]))
print("   every file reads back (JSON, HTML map, QGC plan, GeoJSON, KML in the KML 2.2 "
      "namespace, WPL, CSV)")
EOF

echo "== dronemule reproduce --quick --dask tcp://127.0.0.1:1 (no dask extra)"
set +e
"$work/venv/bin/dronemule" reproduce --quick --dask tcp://127.0.0.1:1 --output repro \
    > repro.out 2> repro.err
code=$?
set -e
cat repro.err | sed 's/^/   stderr: /'
[ "$code" = 2 ] || fail "exit code $code, expected 2"
[ "$(wc -l < repro.err)" = 1 ] || fail "expected one stderr line"
grep -q "^error: .*pip install 'dronemule\[dask\]'" repro.err || fail "no error line naming the extra"
[ ! -e repro/cache ] || fail "trials ran before the error"

echo "OK: plain install plans and exports everything; --dask without the extra is one clear error"
