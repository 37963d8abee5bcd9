"""Fuzzing of every reader and of the CLI with random and mutated bytes and arguments.

The only acceptable outcomes: a result (a plan, exit 0), or an :class:`InputError` -- on the
command line exit 2 with exactly one ``error:`` line on stderr. Any other exception, an
``error: internal error ...`` (exit 1), a traceback or a Python warning on stderr is a bug.
"""

from __future__ import annotations

import contextlib
import io
import json
import shutil
import tempfile
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dronemule.cli import main
from dronemule.errors import InfeasibleError, InputError
from dronemule.io.cetsp_reader import read_cetsp
from dronemule.mission.deployment import load_deployment
from dronemule.io.geojson_reader import read_geojson, read_latlon_csv
from dronemule.io.sensors_csv import csv_kind, read_metric_csv

SETTINGS = dict(deadline=None, derandomize=True, database=None,
                suppress_health_check=list(HealthCheck))

GEOJSON = {"type": "FeatureCollection", "features": [
    {"type": "Feature", "id": 3, "geometry": {"type": "Point", "coordinates": [13.2, 52.1, 28]},
     "properties": {"range_m": 80}},
    {"type": "Feature", "geometry": {"type": "Point", "coordinates": [13.2005, 52.1002, 30]},
     "properties": {"id": "x", "data_bits": 5}},
    {"type": "Feature", "geometry": {"type": "Point", "coordinates": [13.199, 52.1001]},
     "properties": {"elevation_m": 29.5}}]}

SEEDS = {
    "m.csv": b"id,x,y,range_m\na,0,0,50\nb,100,20.5,\nc,-3e2,1e3,10\n",
    "g.csv": b"id,lat,lon,range_m,data_bits\nA,52.1,13.2,80,1000\nB,52.1005,13.2003,,\n"
             b"C,52.099,13.1998,50,5\n",
    "g.geojson": json.dumps(GEOJSON).encode(),
    "c.cetsp": b"//Depot: 0, 0, 0\n// comment\n10 20 0 5 1\n-3 4.5 0 2\n100 100 0 30 2\n",
}

#: tokens that readers tend to trip over
TOKENS = [b"nan", b"NaN", b"inf", b"-Infinity", b"1e999", b"-1e999", b"-0", b"", b" ", b"0x10",
          b"1_000", b"\xff\xfe", b"\x00", b'"', b",", b"\n", b"\r", b"\r\n", b"\xc3\xa9",
          b"9" * 400, b"-1", b"1e-320", b"1e300", b"[", b"]", b"{", b"}", b"null", b"true",
          b"//Depot: nan, 1, 2", b"\xef\xbb\xbf", b"lat", b"x", b"id", b"range_m",
          b"1" * 5000, b"[" * 3000, b"\t", b";", b"\xe2\x80\xa8", b"12345678901234567890" * 30]

READERS = {
    "m.csv": [read_metric_csv, csv_kind],
    "g.csv": [read_latlon_csv, csv_kind],
    "g.geojson": [read_geojson],
    "c.cetsp": [read_cetsp],
}

mutation = st.tuples(st.integers(0, 6), st.integers(0, 10**6), st.integers(0, 255),
                     st.sampled_from(TOKENS), st.integers(1, 64))


def mutate(data: bytes, ops) -> bytes:
    """Apply mutations: bit flips, insertions, deletions, tokens, duplication, truncation."""
    import re

    buf = bytearray(data)
    for op, where, byte, tok, size in ops:
        i = where % (len(buf) + 1)
        if op == 0 and buf:
            buf[min(i, len(buf) - 1)] ^= 1 << (byte % 8)
        elif op == 1:
            buf[i:i] = bytes([byte])
        elif op == 2:
            del buf[i:i + size]
        elif op == 3:
            buf[i:i] = tok
        elif op == 4:
            buf[i:i] = buf[i:i + size * 4]
        elif op == 5:
            del buf[i:]
        else:  # replace one number with a token
            nums = list(re.finditer(rb"[-+0-9.eE]+", bytes(buf)))
            if nums:
                m = nums[where % len(nums)]
                buf[m.start():m.end()] = tok
    return bytes(buf)


def _load(path: Path, geographic: bool):
    return load_deployment(path, range_m=20.0, home_amsl=25.0,
                           start=(52.1, 13.2) if geographic else (0.0, 0.0))


def outcome_ok(fn, path: Path) -> None:
    """``fn(path)`` returns or raises InputError (or InfeasibleError: elevations that put a
    sensor out of the aircraft's reach); nothing else, and no warnings."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            fn(path)
        except (InputError, InfeasibleError):
            pass


@pytest.fixture(scope="module")
def work():
    d = Path(tempfile.mkdtemp(prefix="dronemule-fuzz-"))
    yield d
    shutil.rmtree(d, ignore_errors=True)


def check_readers(work: Path, name: str, data: bytes) -> None:
    f = work / name
    f.write_bytes(data)
    for fn in READERS[name]:
        outcome_ok(fn, f)
    outcome_ok(lambda p: _load(p, name.startswith("g")), f)


@pytest.mark.parametrize("name", sorted(SEEDS))
def test_seed_files_are_valid(work, name):
    f = work / name
    f.write_bytes(SEEDS[name])
    for fn in READERS[name]:
        fn(f)
    assert _load(f, name.startswith("g")).problem.n == 3


@pytest.mark.parametrize("name", sorted(SEEDS))
@settings(max_examples=150, **SETTINGS)
@given(ops=st.lists(mutation, min_size=1, max_size=8))
def test_mutated_files(work, name, ops):
    check_readers(work, name, mutate(SEEDS[name], ops))


@pytest.mark.parametrize("name", sorted(SEEDS))
@settings(max_examples=60, **SETTINGS)
@given(data=st.binary(max_size=300))
def test_random_bytes(work, name, data):
    check_readers(work, name, data)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**400, 10**400) | st.floats()
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner,
                                                                max_size=4),
    max_leaves=12)


@settings(max_examples=200, **SETTINGS)
@given(where=st.sampled_from(["doc", "type", "crs", "features", "feature", "ftype", "geometry",
                              "gtype", "coordinates", "coord0", "coord1", "properties", "pid",
                              "fid", "range_m", "data_bits", "extra"]),
       value=json_values)
def test_geojson_structure(work, where, value):
    doc = json.loads(json.dumps(GEOJSON))
    f0 = doc["features"][0]
    target = {"doc": None, "type": (doc, "type"), "crs": (doc, "crs"),
              "features": (doc, "features"), "feature": (doc["features"], 1),
              "ftype": (f0, "type"), "geometry": (f0, "geometry"),
              "gtype": (f0["geometry"], "type"), "coordinates": (f0["geometry"], "coordinates"),
              "coord0": (f0["geometry"]["coordinates"], 0),
              "coord1": (f0["geometry"]["coordinates"], 1), "properties": (f0, "properties"),
              "pid": (f0["properties"], "id"), "fid": (f0, "id"),
              "range_m": (f0["properties"], "range_m"),
              "data_bits": (f0["properties"], "data_bits"), "extra": (f0["properties"], "z")}
    t = target[where]
    if t is None:
        doc = value
    else:
        t[0][t[1]] = value
    try:
        text = json.dumps(doc, allow_nan=True)
    except ValueError:  # an integer beyond Python's str() digit limit: write it by hand
        text = '{"type": "FeatureCollection", "features": [' + "9" * 5000 + "]}"
    check_readers(work, "g.geojson", text.encode())


cell = st.one_of(st.sampled_from([t.decode("latin-1") for t in TOKENS[:30]]),
                 st.text(max_size=12), st.floats().map(repr),
                 st.integers(-10**30, 10**30).map(str))


@settings(max_examples=150, **SETTINGS)
@given(kind=st.sampled_from(["m.csv", "g.csv"]), row=st.integers(0, 3), col=st.integers(0, 4),
       value=cell)
def test_csv_cells(work, kind, row, col, value):
    lines = SEEDS[kind].decode().splitlines()
    cells = lines[row].split(",")
    cells[col % len(cells)] = value
    lines[row] = ",".join(cells)
    check_readers(work, kind, ("\n".join(lines) + "\n").encode("utf-8", "surrogatepass"))


@settings(max_examples=60, **SETTINGS)
@given(body=st.lists(st.tuples(*[st.one_of(st.floats(), st.integers(-10**20, 10**20),
                                           st.sampled_from(["x", "", "1e999"]))] * 5),
                     max_size=5),
       depot=st.tuples(st.floats(), st.floats()))
def test_cetsp_lines(work, body, depot):
    text = f"//Depot: {depot[0]}, {depot[1]}, 0\n" + "".join(
        " ".join(str(v) for v in row) + "\n" for row in body)
    check_readers(work, "c.cetsp", text.encode())


# ------------------------------------------------------------------------------ the CLI

def run_cli(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with warnings.catch_warnings(record=True) as caught, contextlib.redirect_stderr(err), \
            contextlib.redirect_stdout(io.StringIO()):
        warnings.simplefilter("always")
        code = main([str(a) for a in argv])
    text = err.getvalue()
    for w in caught:  # a Python warning would reach stderr of the real program
        text += f"{w.filename}:{w.lineno}: {w.category.__name__}: {w.message}\n"
    return code, text


def check_cli(argv: list[str], out: Path) -> int:
    shutil.rmtree(out, ignore_errors=True)
    code, err = run_cli(argv)
    lines = [ln for ln in err.splitlines() if not ln.startswith("warning: ")]
    assert code in (0, 2), f"exit {code}: {err[-600:]} (argv {argv})"
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("error: "), (err, argv)
    else:
        doc = json.loads((out / "plan.json").read_text())
        # besides warnings and the progress lines of the phases, exactly the schedule summary
        # of an upload-aware plan
        lines = [ln for ln in lines if not ln.startswith(("candidates: ", "best: "))]
        want = 1 if "schedule" in doc else 0
        assert len(lines) == want and all(ln.startswith("schedule: ") for ln in lines), \
            (err, argv)
        assert doc["feasible"]
    return code


@settings(max_examples=40, **SETTINGS)
@given(name=st.sampled_from(sorted(SEEDS)), ops=st.lists(mutation, max_size=4),
       method=st.sampled_from(["paper", "exact", "best"]), closed=st.booleans())
def test_cli_mutated_files(work, name, ops, method, closed):
    f = work / f"cli-{name}"
    f.write_bytes(mutate(SEEDS[name], ops))
    geo = name.startswith("g")
    argv = ["plan", f, "--range", "25", "--start", "52.1,13.2" if geo else "0,0",
            "--method", method, "--max-iterations", "5", "-q", "-o", work / "out"]
    if not closed:
        argv += ["--end", "52.1004,13.2004" if geo else "200,300"]
    check_cli(argv, work / "out")


NUMS = ["nan", "inf", "-inf", "-1", "0", "1e400", "1e300", "1e-300", "abc", "", "5", "50",
        "1e9", "-0", "3.5", "0x1p3", "1_0", "٣"]
POINTS = ["0,0", "52.1,13.2", "nan,1", "1,2,3", "", ",", "1e300,1e300", "91,0", "52.1005,13.2001",
          "1e10,0", "a,b", "0,1e-320", " 5 , 6 ", "inf,0"]
OPTIONS = {
    "--range": NUMS, "--altitude": NUMS, "--start": POINTS, "--end": POINTS,
    "--method": ["paper", "exact", "best", "bogus", ""], "--candidates": ["1", "0", "-3", "x", "64"],
    "--max-iterations": ["5", "-1", "0", "x", "10"], "--time-limit": NUMS,
    "--seed": ["0", "-5", "99999999999999999999999", "x"], "--speed": NUMS, "--data-bits": NUMS,
    "--export": ["all", "kml", "bogus", "plan,csv", "", ","], "--home-amsl": NUMS,
    "--crs": ["EPSG:32633", "EPSG:4326", "EPSG:99999", "bogus", "EPSG:3857", ""],
    "--firmware": ["px4", "x"], "--scenario": ["/nonexistent/s.toml"],
}


@settings(max_examples=80, **SETTINGS)
@given(name=st.sampled_from(sorted(SEEDS)),
       opts=st.dictionaries(st.sampled_from(sorted(OPTIONS)), st.integers(0, 100), max_size=5),
       flags=st.lists(st.sampled_from(["--closed", "--ensure-a1", "--bogus", "-q"]),
                      max_size=2, unique=True),
       method=st.sampled_from(["paper", "exact", "best"]))
def test_cli_arguments(work, name, opts, flags, method):
    f = work / f"args-{name}"
    f.write_bytes(SEEDS[name])
    geo = name.startswith("g")
    chosen = {"--range": "25", "--start": "52.1,13.2" if geo else "0,0", "--method": method}
    for k, i in opts.items():
        chosen[k] = OPTIONS[k][i % len(OPTIONS[k])]
    argv = ["plan", f, "-o", work / "out", "--max-iterations", "5"]
    for k, v in chosen.items():
        argv += [k, v]
    argv += flags
    if "--max-iterations" in opts:  # keep best deterministic and quick whatever was drawn
        argv += ["--max-iterations", "5"]
    check_cli(argv, work / "out")


@settings(max_examples=60, **SETTINGS)
@given(argv=st.lists(st.one_of(st.sampled_from(sorted(OPTIONS) + ["plan", "demo", "cetsp",
                                                               "range", "--help", "-o"]),
                               st.text(max_size=10)), max_size=6))
def test_cli_random_argv(work, argv):
    """Anything at all on the command line: exit 0 (help), or 2 with one error line."""
    if "demo" in argv or "reproduce" in argv or "range" in argv:
        argv = [a for a in argv if a not in ("demo", "reproduce", "range")]
    argv = [a for a in argv if a not in ("-o", "--output")] + ["-o", str(work / "rnd")]
    code, err = run_cli(argv)
    lines = [ln for ln in err.splitlines() if not ln.startswith("warning: ")]
    assert code in (0, 2), (code, err, argv)
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("error:"), (err, argv)


# ------------------------------------------------------------- regressions the fuzzers found

def test_geojson_integer_too_large_for_a_float(work):
    doc = json.loads(json.dumps(GEOJSON))
    doc["features"][0]["geometry"]["coordinates"][0] = 10**400
    f = work / "big.geojson"
    f.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="finite"):
        read_geojson(f)
    doc = json.loads(json.dumps(GEOJSON))
    doc["features"][0]["properties"]["range_m"] = -(10**400)
    f.write_text(json.dumps(doc))
    with pytest.raises(InputError, match="finite"):
        read_geojson(f)


@pytest.mark.parametrize("argv_tail", [
    ["--range", "1e300", "--start", "0,0"],
    ["--range", "10", "--start", "1e300,0"],
    ["--range", "10", "--start", "0,0", "--end", "0,-1e200"],
])
def test_cli_huge_numbers_are_input_errors(work, argv_tail):
    f = work / "h.csv"
    f.write_bytes(SEEDS["m.csv"].replace(b",50\n", b",\n"))
    assert check_cli(["plan", f, "--method", "exact", "-q", "-o", work / "out", *argv_tail],
                     work / "out") == 2


def test_huge_coordinates_in_files(work):
    f = work / "h.csv"
    f.write_bytes(b"id,x,y\na,1e300,0\nb,0,0\n")
    with pytest.raises(InputError, match="extent"):
        load_deployment(f, range_m=10.0, start=(0.0, 0.0))
    f = work / "h.cetsp"
    f.write_bytes(b"//Depot: 0, 0, 0\n1e300 0 0 5\n")
    with pytest.raises(InputError, match="magnitude"):
        read_cetsp(f)
