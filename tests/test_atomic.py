"""Outputs are written atomically: an existing file is never left half-written, also when the
writer fails or the process is killed (SIGKILL) in the middle of writing a big plan."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dronemule.io.atomic import atomic_write, atomic_write_json, atomic_write_text

pytestmark = pytest.mark.skipif(os.name != "posix", reason="needs SIGKILL")


def test_failed_write_keeps_the_old_file_and_leaves_no_temp(tmp_path):
    target = tmp_path / "plan.json"
    atomic_write_json(target, {"v": 1})

    def boom(p: Path) -> None:
        p.write_text('{"v": 2, "partial": ')
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError):
        atomic_write(target, boom)
    assert json.loads(target.read_text()) == {"v": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]
    with pytest.raises(ValueError):  # NaN is refused before anything replaces the file
        atomic_write_json(target, {"v": float("nan")})
    assert json.loads(target.read_text()) == {"v": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]


def test_new_file_has_usual_permissions_and_replaces_atomically(tmp_path):
    target = tmp_path / "sub" / "x.txt"
    atomic_write_text(target, "one\n")
    assert target.read_text() == "one\n"
    assert (target.stat().st_mode & 0o777) == 0o644
    atomic_write_text(target, "two\n")
    assert target.read_text() == "two\n"


_WRITER = r"""
import json, sys
from dronemule.io.atomic import atomic_write_json
target, n = sys.argv[1], int(sys.argv[2])
k = 0
while True:   # write ever new, big documents until killed
    k += 1
    doc = {"generation": k, "path": [[float(i), float(k)] for i in range(n)], "end": "complete"}
    atomic_write_json(target, doc)
    print(k, flush=True)
"""


def _check_complete(target: Path, n: int) -> int:
    doc = json.loads(target.read_text())  # never partial: always parses ...
    assert doc["end"] == "complete" and len(doc["path"]) == n  # ... and is whole
    return int(doc["generation"])


def test_sigkill_while_writing_never_leaves_a_partial_file(tmp_path):
    target = tmp_path / "plan.json"
    n = 200_000  # about 6 MB of JSON per generation: the kill lands mid-write
    atomic_write_json(target, {"generation": 0, "path": [[0.0, 0.0]] * n, "end": "complete"})
    rng = np.random.default_rng(0)
    seen = set()
    for round_ in range(6):
        proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(target), str(n)],
                                stdout=subprocess.PIPE, text=True)
        try:
            assert proc.stdout is not None
            proc.stdout.readline()  # at least one generation written by this process
            time.sleep(float(rng.uniform(0.0, 0.6)))
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait(timeout=30)
        seen.add(_check_complete(target, n))
    assert max(seen) >= 1
    # a killed writer may leave its temporary file behind, never under the target's name
    for p in tmp_path.iterdir():
        assert p.name == "plan.json" or (p.name.startswith(".plan.json.") and
                                         p.name.endswith(".tmp"))


def _deployment(path: Path, n: int, seed: int) -> Path:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 20_000, (n, 2))
    path.write_text("id,x,y\n" + "".join(f"s{i},{x:.2f},{y:.2f}\n" for i, (x, y) in
                                          enumerate(xy)))
    return path


def test_cli_plan_killed_or_failing_keeps_plan_json_whole(tmp_path):
    out = tmp_path / "out"
    small = _deployment(tmp_path / "small.csv", 50, 1)
    big = _deployment(tmp_path / "big.csv", 3000, 2)
    cli = [sys.executable, "-c", "import sys; from dronemule.cli import main; sys.exit(main())"]
    # one flight whatever the battery: the far corner is beyond a sortie from (0, 0)
    base = ["--range", "150", "--start", "0,0", "--method", "exact", "--battery-j", "1e12", "-q",
            "-o", str(out)]
    run = subprocess.run(cli + ["plan", str(small), *base], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    old = (out / "plan.json").read_bytes()
    assert len(json.loads(old)["sensors"]) == 50
    # a run that fails on its input leaves the previous outputs alone
    bad = tmp_path / "bad.csv"
    bad.write_text("id,x,y\na,1,nan\n")
    run = subprocess.run(cli + ["plan", str(bad), *base], capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 2 and run.stderr.startswith("error:")
    assert (out / "plan.json").read_bytes() == old
    # killed at various moments of a bigger run: old file intact or new one complete
    rng = np.random.default_rng(3)
    for _ in range(3):
        proc = subprocess.Popen(cli + ["plan", str(big), *base], stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        time.sleep(float(rng.uniform(0.5, 6.0)))
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        doc = json.loads((out / "plan.json").read_text())
        assert len(doc["sensors"]) in (50, 3000) and doc["feasible"]
        png = (out / "plan.png").read_bytes()
        assert png.startswith(b"\x89PNG") and png.rstrip().endswith(b"IEND\xaeB`\x82")
