"""Packaging: a plain install (no extras) plans and exports, ``--dask`` without the extra is one
clear error, and constraints.txt pins every distribution the project needs, within the bounds
pyproject.toml declares.

A plain install is simulated in a subprocess whose import system refuses every distribution
that only the extras bring in (derived from pyproject.toml and the installed metadata, not from
a hand-written list); scripts/check-fresh-install.sh does the real thing in a new venv.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import tomllib
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import pytest
from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
SELF = canonicalize_name(PYPROJECT["name"])


def _needed(reqs: list[str]) -> set[str]:
    """Canonical names of the installed distributions ``reqs`` pull in, transitively."""
    env = dict(default_environment())
    out: dict[str, set[str]] = {}
    todo = [Requirement(r) for r in reqs]
    while todo:
        req = todo.pop()
        name = canonicalize_name(req.name)
        extras = {canonicalize_name(e) for e in req.extras}
        if name == SELF or (name in out and extras <= out[name]):
            continue
        out.setdefault(name, set()).update(extras)
        for raw in metadata.distribution(req.name).requires or []:
            sub = Requirement(raw)
            if sub.marker is None or any(sub.marker.evaluate({**env, "extra": e})
                                         for e in out[name] | {""}):
                todo.append(sub)
    return set(out)


def _extras_only_modules() -> list[str]:
    """Top-level import names of the distributions only the optional extras bring in."""
    default = _needed(PYPROJECT["dependencies"])
    extra = _needed([r for deps in PYPROJECT["optional-dependencies"].values() for r in deps])
    only = extra - default
    mods = {m for m, dists in metadata.packages_distributions().items()
            if m.isidentifier() and any(canonicalize_name(d) in only for d in dists)
            and not any(canonicalize_name(d) in default for d in dists)}
    return sorted(mods)


# A plain install: an import hook refusing the extras' modules, then the CLI.
_PLAIN = textwrap.dedent("""
    import sys
    # (what site already imported at start-up, e.g. setuptools' _distutils_hack, stays)
    BLOCKED = set(sys.argv[1].split(",")) - {m.partition(".")[0] for m in sys.modules}

    class Refuse:
        def find_spec(self, name, path=None, target=None):
            if name.partition(".")[0] in BLOCKED:
                raise ModuleNotFoundError(f"No module named {name!r} (plain install)", name=name)
            return None

    sys.meta_path.insert(0, Refuse())
    from dronemule.cli import main
    code = main(sys.argv[2:])
    leaked = sorted(m for m in sys.modules if m.partition(".")[0] in BLOCKED)
    print("LEAKED:" + ",".join(leaked), file=sys.stderr)
    sys.exit(code)
""")


def _plain_cli(args: list[str], tmp_path: Path) -> subprocess.CompletedProcess:
    blocked = _extras_only_modules()
    return subprocess.run([sys.executable, "-c", _PLAIN, ",".join(blocked), *args],
                          capture_output=True, text=True, cwd=tmp_path, timeout=600)


def _geojson(path: Path) -> None:
    feats = [{"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat]},
              "properties": {"id": f"s{i}"}}
             for i, (lat, lon) in enumerate([(-38.150, 144.32), (-38.140, 144.35),
                                             (-38.120, 144.37), (-38.110, 144.40),
                                             (-38.135, 144.39)])]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": feats}))


def test_extras_only_modules_cover_the_known_ones():
    """The derived block list holds what a plain install must do without (not vacuous)."""
    mods = set(_extras_only_modules())
    assert {"lxml", "shapely", "distributed", "dask", "fastkml", "pytest"} <= mods
    assert not {"numpy", "scipy", "matplotlib", "pyproj", "numba", "ortools"} & mods


@pytest.mark.timeout(600)
def test_plain_install_plans_and_exports_everything(tmp_path):
    _geojson(tmp_path / "farm.geojson")
    out = tmp_path / "mission"
    p = _plain_cli(["plan", "farm.geojson", "--range", "600", "--altitude", "60",
                    "--start", "-38.15,144.30", "--end", "-38.10,144.42",
                    "--max-iterations", "20", "--export", "all", "--output", str(out)],
                   tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stderr.splitlines()[-1] == "LEAKED:", p.stderr   # no extra's module imported
    for name in ("plan.json", "plan.png", "plan.plan", "plan.waypoints", "plan.kml",
                 "plan.geojson", "plan.csv"):
        assert (out / name).stat().st_size > 0, name
    # the KML (now written without lxml) is well-formed and in the KML 2.2 namespace
    root = ET.parse(out / "plan.kml").getroot()
    assert root.tag == "{http://www.opengis.net/kml/2.2}kml"
    ns = {"k": "http://www.opengis.net/kml/2.2"}
    names = [e.text for e in root.iterfind(".//k:Folder[k:name='Sensors']/k:Placemark/k:name",
                                           ns)]
    assert names == [f"s{i}" for i in range(5)]


def test_dask_without_the_extra_is_one_clear_error(tmp_path):
    p = _plain_cli(["reproduce", "--quick", "--dask", "tcp://127.0.0.1:1", "--output",
                    str(tmp_path / "r")], tmp_path)
    assert p.returncode == 2, p.stderr
    lines = [ln for ln in p.stderr.splitlines() if not ln.startswith("LEAKED:")]
    assert len(lines) == 1 and lines[0].startswith("error:"), p.stderr
    assert "pip install 'dronemule[dask]'" in lines[0]
    assert not (tmp_path / "r" / "cache").exists()      # failed before running anything


def test_kml_refuses_text_xml_cannot_hold(tmp_path, capsys):
    from dronemule.cli import main

    f = tmp_path / "farm.geojson"
    _geojson(f)
    doc = json.loads(f.read_text())
    doc["features"][2]["properties"]["id"] = "pump\x01"
    f.write_text(json.dumps(doc))
    code = main(["plan", str(f), "--range", "600", "--altitude", "60", "--start", "-38.15,144.30",
                 "--method", "exact", "--export", "kml", "--output", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error:") and "U+0001" in err, err
    assert not (tmp_path / "o" / "plan.kml").exists()


# --------------------------------------------------------------------------- metadata
def test_pyproject_dependencies_and_license():
    default = {canonicalize_name(Requirement(r).name) for r in PYPROJECT["dependencies"]}
    extras = PYPROJECT["optional-dependencies"]
    assert "shapely" not in default and "dask" not in default and "lxml" not in default
    assert any(Requirement(r).name == "dask" and "distributed" in Requirement(r).extras
               for r in extras["dask"])
    assert "shapely" in {canonicalize_name(Requirement(r).name) for r in extras["test"]}
    assert PYPROJECT["license"] == "MIT"                 # an SPDX expression (PEP 639)
    build = tomllib.loads((ROOT / "pyproject.toml").read_text())["build-system"]["requires"]
    st = [Requirement(r) for r in build if Requirement(r).name == "setuptools"]
    assert st and not st[0].specifier.contains("76.9")   # PEP 639 needs setuptools >= 77


def _pins() -> dict[str, tuple[str, str]]:
    pins: dict[str, tuple[str, str]] = {}
    for line in (ROOT / "constraints.txt").read_text(encoding="utf-8").splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        name, sep, version = line.partition("==")
        assert sep and version and " " not in line, line
        assert canonicalize_name(name) not in pins, f"pinned twice: {name}"
        pins[canonicalize_name(name)] = (name, version)
    return pins


def test_constraints_pin_exactly_what_the_project_needs():
    pins = _pins()
    needed = _needed(PYPROJECT["dependencies"]
                     + [r for deps in PYPROJECT["optional-dependencies"].values() for r in deps])
    assert SELF not in pins
    assert sorted(needed - set(pins)) == [], "needed but not pinned"
    assert sorted(set(pins) - needed) == [], "pinned but not needed"


def test_constraints_respect_the_lower_bounds():
    pins = _pins()
    for raw in PYPROJECT["dependencies"] + [r for deps in
                                            PYPROJECT["optional-dependencies"].values()
                                            for r in deps]:
        req = Requirement(raw)
        name = canonicalize_name(req.name)
        if name == SELF:
            continue
        assert req.specifier.contains(pins[name][1], prereleases=True), (raw, pins[name])


def test_setup_installs_what_constraints_pin():
    """The venv ``make setup`` built holds the pinned versions (the Makefile uses the file)."""
    make = (ROOT / "Makefile").read_text()
    assert "-c constraints.txt" in make
    for name, (raw, version) in _pins().items():
        assert metadata.version(raw) == version, raw
