"""Packaging: a plain install (no extras) plans and exports, ``--dask`` without the extra is one
clear error, every module the package imports is a declared dependency, the hashed locks
(requirements/*.lock) pin every distribution the project needs, within the bounds pyproject.toml
declares, and a cold numba cache is announced once.

A plain install is simulated in a subprocess whose import system refuses every distribution
that only the extras bring in (derived from pyproject.toml and the installed metadata, not from
a hand-written list); scripts/check-fresh-install.sh does the real thing in a new venv.
"""

from __future__ import annotations

import argparse
import ast
import io
import json
import re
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
LOCKS = {"run": ROOT / "requirements" / "run.lock", "test": ROOT / "requirements" / "test.lock"}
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
    assert {"lxml", "distributed", "dask", "fastkml", "pytest"} <= mods
    assert "shapely" not in mods   # the zones need it at run time
    assert not {"numpy", "scipy", "matplotlib", "pyproj", "numba", "ortools"} & mods


@pytest.mark.timeout(600)
def test_plain_install_plans_and_exports_everything(tmp_path):
    from dronemule import warmup

    _geojson(tmp_path / "farm.geojson")
    out = tmp_path / "mission"
    cold = not warmup.cache_is_warm()
    p = _plain_cli(["plan", "farm.geojson", "--range", "600", "--altitude", "60",
                    "--start", "-38.15,144.30", "--end", "-38.10,144.42",
                    "--max-iterations", "20", "--export", "all", "--output", str(out)],
                   tmp_path)
    assert p.returncode == 0, p.stderr
    assert p.stderr.splitlines()[-1] == "LEAKED:", p.stderr   # no extra's module imported
    # the cold-cache note exactly when nothing was cached, and the run's kernels are found
    # where numba really put them (so a warm cache, e.g. after make setup, prints nothing)
    assert p.stderr.count(warmup.NOTE) == int(cold), p.stderr
    assert warmup.cache_is_warm()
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
    assert "dask" not in default and "lxml" not in default
    assert "shapely" in default                          # the no-fly zones and the fence
    assert any(Requirement(r).name == "dask" and "distributed" in Requirement(r).extras
               for r in extras["dask"])
    assert "shapely" in {canonicalize_name(Requirement(r).name) for r in extras["test"]}
    assert PYPROJECT["license"] == "MIT"                 # an SPDX expression (PEP 639)
    build = tomllib.loads((ROOT / "pyproject.toml").read_text())["build-system"]["requires"]
    st = [Requirement(r) for r in build if Requirement(r).name == "setuptools"]
    assert st and not st[0].specifier.contains("76.9")   # PEP 639 needs setuptools >= 77


def test_runtime_dependencies_hold_pyvrp_and_a_safe_multipart():
    deps = {canonicalize_name(Requirement(r).name): Requirement(r)
            for r in PYPROJECT["dependencies"]}
    assert "pyvrp" in deps                    # the sortie planner's VRP start, not test-only
    assert deps["pyvrp"].specifier.contains("0.14.1") and not deps["pyvrp"].specifier.contains(
        "0.13.9")
    mp = deps["python-multipart"].specifier
    assert not mp.contains("0.0.17") and mp.contains("0.0.18"), mp
    test = {canonicalize_name(Requirement(r).name) for r in PYPROJECT["optional-dependencies"]
            ["test"]}
    assert {"ruff", "mypy", "pytest"} <= test


# --------------------------------------------------------------------------- imports
#: import name -> distribution, where they differ
IMPORT_TO_DIST = {"yaml": "pyyaml", "sklearn": "scikit-learn", "multipart": "python-multipart",
                  "python_multipart": "python-multipart", "PIL": "pillow",
                  "distributed": "dask", "google": "protobuf", "dateutil": "python-dateutil"}
#: dependencies the package never imports by name
NOT_IMPORTED = {"python-multipart": "starlette's request.form() parses the uploads with it"}


def _third_party_imports(folder: Path) -> dict[str, set[str]]:
    """Top-level names of the absolute imports in every ``.py`` under ``folder`` (lazy ones
    inside functions included), stdlib and local modules left out -> the files importing them."""
    local = {p.stem for p in folder.glob("*.py")}          # the tests' helper modules
    found: dict[str, set[str]] = {}
    for f in sorted(folder.rglob("*.py")):
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for n in names:
                top = n.partition(".")[0]
                if top not in sys.stdlib_module_names and top not in local | {"dronemule"}:
                    found.setdefault(top, set()).add(f.relative_to(ROOT).as_posix())
    return found


def _declared(*extras: str) -> set[str]:
    raw = list(PYPROJECT["dependencies"])
    for e in extras:
        raw += PYPROJECT["optional-dependencies"][e]
    return {canonicalize_name(Requirement(r).name) for r in raw}


def test_every_module_the_package_imports_is_declared():
    imports = _third_party_imports(ROOT / "src" / "dronemule")
    assert {"numpy", "scipy", "numba", "ortools", "pyvrp", "starlette"} <= set(imports)
    runtime, dask = _declared(), _declared("dask")
    missing = {}
    for mod, files in imports.items():
        dist = canonicalize_name(IMPORT_TO_DIST.get(mod, mod))
        # dask's modules only lazily, for the optional extra (the plain-install test checks it)
        if dist not in (dask if dist == "dask" else runtime):
            missing[mod] = sorted(files)
    assert not missing, f"imported but not declared in pyproject.toml: {missing}"
    used = {canonicalize_name(IMPORT_TO_DIST.get(m, m)) for m in imports} | set(NOT_IMPORTED)
    assert sorted(runtime - used) == [], "declared runtime dependencies nothing imports"


def test_every_module_the_tests_import_is_declared():
    imports = _third_party_imports(ROOT / "tests")
    assert {"pytest", "shapely", "hypothesis"} <= set(imports)
    declared = _declared("test")
    missing = {m: sorted(f) for m, f in imports.items()
               if canonicalize_name(IMPORT_TO_DIST.get(m, m)) not in declared}
    assert not missing, f"imported by the tests but not in the test extra: {missing}"


# --------------------------------------------------------------------------- locks
def _lock(path: Path) -> dict[str, tuple[str, Requirement, list[str]]]:
    """canonical name -> (version, requirement with marker, hashes) of a hashed lock file."""
    text = path.read_text(encoding="utf-8")
    out: dict[str, tuple[str, Requirement, list[str]]] = {}
    for line in text.replace("\\\n", " ").splitlines():
        line = line.partition(" #")[0].strip()
        if not line or line.startswith("#"):
            continue
        spec, _, rest = line.partition(" --hash=")
        hashes = re.findall(r"sha256:[0-9a-f]{64}", line)
        assert rest and len(hashes) == line.count("--hash="), f"{path.name}: no hash: {line}"
        req = Requirement(spec)
        (pin,) = req.specifier
        assert pin.operator == "==", line
        name = canonicalize_name(req.name)
        assert name not in out, f"{path.name}: pinned twice: {name}"
        out[name] = (pin.version, req, hashes)
    assert out, path
    return out


def _applies_here(req: Requirement) -> bool:
    return req.marker is None or req.marker.evaluate()


def test_locks_exist_and_every_requirement_carries_hashes():
    for path in LOCKS.values():
        lock = _lock(path)                  # asserts a sha256 hash on every requirement line
        raw = [ln for ln in path.read_text().splitlines() if ln and not ln[0].isspace()
               and not ln.startswith("#")]
        assert len(raw) == len(lock)
        assert all(h for _, _, h in lock.values())
    run, test = _lock(LOCKS["run"]), _lock(LOCKS["test"])
    # the runtime lock is the test lock's runtime part: the same versions and files
    assert {n: v[::2] for n, v in run.items()} == {n: test[n][::2] for n in run}


def test_no_setuptools_pin_with_known_advisories():
    """Nothing pins (or caps) setuptools below 70 (65.5.0, the old venv default, has CVEs)."""
    files = [ROOT / "pyproject.toml", ROOT / "Makefile", *sorted((ROOT / "requirements").iterdir()),
             *sorted((ROOT / "scripts").iterdir()), *sorted(ROOT.glob("*.txt"))]
    pat = re.compile(r"setuptools\s*(==|<=|<|~=|===)\s*([0-9][0-9.]*)", re.IGNORECASE)
    for f in files:
        if f.is_file():
            for op, version in pat.findall(f.read_text(encoding="utf-8")):
                assert int(version.split(".")[0]) >= 70, f"{f.name}: setuptools{op}{version}"
    for path in LOCKS.values():     # built with --no-build-isolation: the build requirement
        version = _lock(path)["setuptools"][0]
        build = tomllib.loads((ROOT / "pyproject.toml").read_text())["build-system"]["requires"]
        assert all(Requirement(r).specifier.contains(version) for r in build
                   if Requirement(r).name == "setuptools"), (path.name, version)


def test_locks_pin_exactly_what_the_project_needs():
    """(Resolved against the installed metadata: the venv make setup built.)"""
    for key, extras in (("run", []), ("test", list(PYPROJECT["optional-dependencies"]))):
        lock = _lock(LOCKS[key])
        here = {n for n, (_, req, _) in lock.items() if _applies_here(req)}
        needed = _needed(PYPROJECT["dependencies"]
                         + [r for e in extras for r in PYPROJECT["optional-dependencies"][e]])
        assert SELF not in lock
        assert sorted(needed - here) == [], f"{key}.lock: needed but not locked"
        assert sorted(here - needed - {"setuptools"}) == [], f"{key}.lock: locked, not needed"


def test_locks_respect_the_lower_bounds():
    lock = _lock(LOCKS["test"])
    for raw in PYPROJECT["dependencies"] + [r for deps in
                                            PYPROJECT["optional-dependencies"].values()
                                            for r in deps]:
        req = Requirement(raw)
        name = canonicalize_name(req.name)
        if name != SELF:
            assert req.specifier.contains(lock[name][0], prereleases=True), (raw, lock[name])


def test_setup_installs_what_the_lock_pins():
    """make setup / make demo install the locks with --require-hashes; this venv holds them."""
    make = (ROOT / "Makefile").read_text()
    assert "--require-hashes -r" in make
    assert "requirements/test.lock" in make and "requirements/run.lock" in make
    for version, req, _ in _lock(LOCKS["test"]).values():
        if _applies_here(req):
            assert metadata.version(req.name) == version, req.name


# --------------------------------------------------------------------------- numba cache note
@pytest.fixture
def fake_package(tmp_path, monkeypatch):
    """A package tree with no cached kernels, in place of dronemule's for the cache check."""
    from dronemule import warmup

    pkg = tmp_path / "pkg"
    for sub in ("", "planning", "planning/search"):
        (pkg / sub).mkdir(parents=True, exist_ok=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "planning" / "__pycache__").mkdir()
    (pkg / "planning" / "__pycache__" / "geometry.cpython-311.pyc").write_bytes(b"")
    monkeypatch.setattr(warmup, "PACKAGE_DIR", pkg)
    monkeypatch.setattr(warmup, "_noted", False)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.delenv("NUMBA_DISABLE_JIT", raising=False)
    return pkg


def _note(command: str = "plan", **kw) -> tuple[bool, str]:
    from dronemule import warmup

    buf = io.StringIO()
    printed = warmup.note_if_cold(argparse.Namespace(command=command, **kw), stream=buf)
    return printed, buf.getvalue()


def test_cold_cache_note_once_per_process(fake_package):
    from dronemule import warmup

    assert _note("plan") == (True, warmup.NOTE)
    assert warmup.NOTE.count("\n") == 1 and warmup.NOTE.startswith("note: ")
    assert "dronemule warmup" in warmup.NOTE
    assert _note("plan") == (False, "")          # once per process
    assert _note("demo") == (False, "")


def test_cold_cache_note_only_for_planning_commands(fake_package):
    for command in ("warmup", "serve", None):
        assert _note(command) == (False, "")
    assert _note("plan", quiet=True) == (False, "")
    assert _note("cetsp", quiet=False)[0]


def test_no_note_when_a_kernel_is_cached(fake_package, monkeypatch):
    from dronemule import warmup

    idx = fake_package / "planning" / "search" / "__pycache__" / "sweep._sweep-42.py311.nbi"
    idx.parent.mkdir()
    idx.write_bytes(b"")
    assert warmup.cache_is_warm()
    assert _note("plan") == (False, "")
    monkeypatch.setenv("NUMBA_DISABLE_JIT", "1")
    idx.unlink()
    assert _note("plan") == (False, "")          # nothing is compiled without the JIT


def test_note_follows_numba_cache_dir(fake_package, tmp_path, monkeypatch):
    """With NUMBA_CACHE_DIR numba caches there only, in a sub-folder named as numba names it."""
    from numba.core.caching import UserProvidedCacheLocator

    from dronemule import warmup

    (fake_package / "planning" / "__pycache__" / "geometry.dist-7.py311.nbi").write_bytes(b"")
    assert warmup.cache_is_warm()
    cache = tmp_path / "numba-cache"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    assert not warmup.cache_is_warm()            # the in-tree index no longer counts
    folder = fake_package / "planning"
    sub = UserProvidedCacheLocator.get_suitable_cache_subpath(str(folder / "geometry.py"))
    assert warmup.cache_locations()[1] == cache / sub
    (cache / sub).mkdir(parents=True)
    (cache / sub / "geometry.dist-7.py311.nbi").write_bytes(b"")
    assert warmup.cache_is_warm()
    assert _note("plan") == (False, "")


@pytest.mark.timeout(600)
def test_warmup_sub_command_caches_the_kernels(capsys):
    from dronemule import warmup
    from dronemule.cli import build_parser, main
    from dronemule.cli import warmup as warmup_cli

    args = build_parser().parse_args(["warmup"])
    assert args.command == "warmup" and args.func is warmup_cli.run
    assert main(["warmup"]) == 0              # seconds once cached (make setup ran it)
    out, err = capsys.readouterr()
    assert out.startswith("dronemule: numba kernels compiled and cached in "), out
    assert warmup.NOTE not in err and "compiling" in err
    assert warmup.cache_is_warm()
