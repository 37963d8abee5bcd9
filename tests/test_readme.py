"""The README's commands and Python examples run as written, on a copy of ``examples/``.

What is taken from the README:

* shell commands: the lines of its ```` ```sh ````, ```` ```bash ```` and ```` ```console ````
  blocks (a leading ``$ `` prompt is dropped, a trailing ``\\`` continues the command on the
  next line, ``# ...`` comments and lines are ignored). A command that starts with
  ``dronemule`` or ``.venv/bin/dronemule`` is run with the package's CLI in this process
  (``dronemule.cli.main``), with the current folder a temporary one that holds a copy of the
  repository's ``examples/``; it must exit 0 and every path it names with ``--output`` must
  exist. ``make TARGET`` lines are not run (they set up or test this repository), but each
  target must exist in the Makefile. Other programs (``curl`` against a running server) are
  not run.
* not run either: ``dronemule serve`` (a server that runs until Ctrl-C), and every command that
  follows a comment line starting with ``# (not run by the tests`` in the same block, up to the
  next blank line;
* Python: every ```` ```python ```` block, executed in the same temporary folder (each block is
  self-contained).

The budget is smaller than the README's, to keep ``make test`` fast: a ``plan`` command whose
search could last more than 5 s (a ``--time-limit`` above 5, or none and no
``--max-iterations``, which is the 10 s default) or that has ``--max-iterations`` above 20 gets
``--max-iterations 20``, with its time limit kept at most 5 s (the plan then depends on the
iteration budget only); ``optimize-range`` gets ``--iterations 20``; ``cetsp`` (time limit only)
runs for at most 5 s. In the Python blocks ``MaxIterations(N)`` above 20 becomes
``MaxIterations(20)`` and ``MaxRuntime(S)`` above 5 becomes ``MaxRuntime(5)``. The outputs the
README prints are those of its own budgets; they are not compared here.
"""

from __future__ import annotations

import re
import shlex
import shutil
from pathlib import Path

import pytest

from dronemule.cli import main

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
EXAMPLES = ROOT / "examples"
SHELL = ("sh", "bash", "console")
SKIP_MARK = "# (not run by the tests"
#: the budget of the tests (see the module docstring)
MAX_ITERATIONS = 20
MAX_SECONDS = 5.0


def _blocks(text: str) -> list[tuple[str, int, list[str]]]:
    """``(language, line number of the first line, lines)`` of every fenced code block."""
    out: list[tuple[str, int, list[str]]] = []
    lang, start, body = None, 0, []
    for no, line in enumerate(text.splitlines(), start=1):
        fence = re.match(r"^```\s*([\w+-]*)\s*$", line)
        if fence and lang is None:
            lang, start, body = fence.group(1).lower(), no + 1, []
        elif line.startswith("```") and lang is not None:
            out.append((lang, start, body))
            lang = None
        elif lang is not None:
            body.append(line)
    assert lang is None, f"README.md: the code block opened at line {start - 1} is not closed"
    return out


def shell_commands(text: str) -> list[tuple[int, str, bool]]:
    """``(line, command, run)`` of the shell blocks: continuations joined, prompts dropped;
    ``run`` is False after a ``# (not run by the tests`` comment (up to a blank line)."""
    cmds: list[tuple[int, str, bool]] = []
    for lang, start, body in _blocks(text):
        if lang not in SHELL:
            continue
        skip, pending, first = False, "", 0
        for no, raw in enumerate(body, start=start):
            line = raw.strip()
            if not pending:
                if not line:
                    skip = False
                    continue
                if line.startswith("#"):
                    skip |= line.startswith(SKIP_MARK)
                    continue
                if line.startswith("$ "):
                    line = line[2:]
                first = no
            if line.endswith("\\"):
                pending += line[:-1].rstrip() + " "
                continue
            cmds.append((first, pending + line, not skip))
            pending = ""
        assert not pending, f"README.md line {first}: a command ends with a continuation"
    return cmds


def python_blocks(text: str) -> list[tuple[int, str]]:
    return [(start, "\n".join(body)) for lang, start, body in _blocks(text)
            if lang == "python"]


def _argv(command: str) -> list[str] | None:
    """The dronemule arguments of a command line (None: not a dronemule command)."""
    words = shlex.split(command, comments=True)
    if not words or Path(words[0]).name != "dronemule":
        return None
    return words[1:]


def _option(argv: list[str], name: str) -> str | None:
    for i, a in enumerate(argv):
        if a == name and i + 1 < len(argv):
            return argv[i + 1]
        if a.startswith(name + "="):
            return a.split("=", 1)[1]
    return None


def _set(argv: list[str], name: str, value: str) -> list[str]:
    """``argv`` with option ``name`` set to ``value`` (replaced, or appended)."""
    out, i, done = [], 0, False
    while i < len(argv):
        a = argv[i]
        if a == name:
            out += [name, value]
            i, done = i + 2, True
            continue
        if a.startswith(name + "="):
            out.append(f"{name}={value}")
            i, done = i + 1, True
            continue
        out.append(a)
        i += 1
    return out if done else out + [name, value]


def budgeted(argv: list[str]) -> list[str]:
    """The command with the tests' budget (see the module docstring)."""
    cmd = argv[0] if argv else ""
    limit = _option(argv, "--time-limit")
    if cmd == "plan":
        iters = _option(argv, "--max-iterations")
        long = (float(limit) > MAX_SECONDS) if limit is not None else iters is None
        if long or (iters is not None and int(iters) > MAX_ITERATIONS):
            argv = _set(argv, "--max-iterations", str(MAX_ITERATIONS))
        if limit is not None and float(limit) > MAX_SECONDS:
            argv = _set(argv, "--time-limit", str(MAX_SECONDS))
    elif cmd == "optimize-range":
        iters = _option(argv, "--iterations")
        if iters is None or int(iters) > MAX_ITERATIONS:
            argv = _set(argv, "--iterations", str(MAX_ITERATIONS))
    elif cmd == "cetsp":
        if limit is None or float(limit) > MAX_SECONDS:
            argv = _set(argv, "--time-limit", str(MAX_SECONDS))
    return argv


def budgeted_python(code: str) -> str:
    code = re.sub(r"MaxIterations\((\d+)\)",
                  lambda m: f"MaxIterations({min(int(m.group(1)), MAX_ITERATIONS)})", code)
    return re.sub(r"MaxRuntime\(([\d.]+)\)",
                  lambda m: f"MaxRuntime({min(float(m.group(1)), MAX_SECONDS):g})", code)


TEXT = README.read_text(encoding="utf-8")
COMMANDS = shell_commands(TEXT)
RUN = [(no, c) for no, c, run in COMMANDS
       if run and (a := _argv(c)) is not None and a[:1] != ["serve"]]
MAKE = [(no, c) for no, c, _ in COMMANDS if shlex.split(c, comments=True)[:1] == ["make"]]
PYTHON = python_blocks(TEXT)


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """A temporary folder with a copy of ``examples/``, as the current folder."""
    shutil.copytree(EXAMPLES, tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_the_readme_has_what_this_file_runs():
    assert len(RUN) >= 8 and len(PYTHON) >= 3 and MAKE
    assert any(_argv(c)[0] == "plan" and "--bases" in c for _, c in RUN)
    for no, c in RUN:   # the README's example files are in examples/ (or written before)
        for word in shlex.split(c, comments=True)[1:]:
            if re.search(r"\.(csv|geojson|json|toml|cetsp)$", word) and \
                    _option(shlex.split(c, comments=True), "--output") != word:
                assert (word.startswith("examples/") and (ROOT / word).is_file()) or \
                    _writer_of(word) is not None, (no, word)


def _writer_of(path: str) -> list[str] | None:
    """The README command that writes ``path`` (a file in its --output folder), if any."""
    for _, c in RUN:
        argv = _argv(c)
        out = _option(argv, "--output") or _option(argv, "-o")
        if out is not None and path.startswith(out.rstrip("/") + "/"):
            return argv
    return None


@pytest.mark.parametrize("no, command", MAKE, ids=[f"line{n}" for n, _ in MAKE])
def test_make_targets_exist(no, command):
    targets = re.findall(r"^([\w.-]+):", (ROOT / "Makefile").read_text(), flags=re.M)
    for target in shlex.split(command, comments=True)[1:]:
        assert target in targets, f"README.md line {no}: no make target {target!r}"


@pytest.mark.timeout(120)
@pytest.mark.parametrize("no, command", RUN, ids=[f"line{n}" for n, _ in RUN])
def test_command_runs(no, command, workdir, capsys):
    argv = budgeted(_argv(command))
    for word in argv[1:]:   # a command that reads what an earlier one wrote runs after it
        before = _writer_of(word) if word.startswith("out/") else None
        if before is not None and not (workdir / word).exists():
            assert main(budgeted(before)) == 0, capsys.readouterr().err
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 0, f"README.md line {no}: {shlex.join(argv)}\n{out}{err}"
    output = _option(argv, "--output") or _option(argv, "-o")
    if output is not None:
        target = workdir / output
        assert target.exists(), f"README.md line {no}: {output} not written"
        if target.is_dir():
            assert any(target.iterdir()), f"README.md line {no}: {output} is empty"


@pytest.mark.timeout(120)
@pytest.mark.parametrize("no, code", PYTHON, ids=[f"line{n}" for n, _ in PYTHON])
def test_python_block_runs(no, code, workdir):
    # padded so that a traceback gives the README's line numbers
    source = "\n" * (no - 1) + budgeted_python(code)
    exec(compile(source, "README.md", "exec"), {"__name__": "readme"})
    for out in re.findall(r"""\.write\(\s*["']([^"']+)["']""", code):
        assert (workdir / out / "plan.json").is_file(), f"README.md line {no}: {out}"


def test_the_sorties_example_equals_its_command(workdir, capsys):
    """The README: the sorties of the plan_mission example are those of the command after it."""
    import json

    no, code = next((n, c) for n, c in PYTHON if "bases=" in c and "plan_mission" in c)
    cno, command = next((n, c) for n, c in RUN if n > no)
    assert "--bases" in command and "--max-iterations" in command, (cno, command)
    exec(compile(budgeted_python(code), "README.md", "exec"), {"__name__": "readme"})
    argv = budgeted(_argv(command))
    assert main(argv) == 0, capsys.readouterr().err
    api_out = re.findall(r"""\.write\(\s*["']([^"']+)["']""", code)[0]
    api = json.loads((workdir / api_out / "plan.json").read_text())
    cli = json.loads((workdir / _option(argv, "--output") / "plan.json").read_text())
    assert api["n_sorties"] > 1 and api["sorties"] == cli["sorties"]


def test_budget_rules():
    assert budgeted(["plan", "f.csv", "--output", "o"])[-2:] == ["--max-iterations", "20"]
    assert budgeted(["plan", "f.csv", "--max-iterations", "150"]) == \
        ["plan", "f.csv", "--max-iterations", "20"]
    short = ["plan", "f.csv", "--time-limit", "3"]
    assert budgeted(short) == short
    assert budgeted(["plan", "f.csv", "--time-limit=60"]) == \
        ["plan", "f.csv", "--time-limit=5.0", "--max-iterations", "20"]
    assert budgeted(["cetsp", "i.cetsp", "--time-limit", "60"]) == \
        ["cetsp", "i.cetsp", "--time-limit", "5.0"]
    assert budgeted(["optimize-range", "f.csv"])[-2:] == ["--iterations", "20"]
    assert budgeted_python("stop=MaxIterations(100)) MaxRuntime(5) MaxRuntime(30)") == \
        "stop=MaxIterations(20)) MaxRuntime(5) MaxRuntime(5)"
    cmds = shell_commands("```sh\n$ dronemule plan a \\\n  --x 1  # c\n# (not run by the tests)\n"
                          "dronemule b\n\ndronemule c\n```\n")
    assert [(c, r) for _, c, r in cmds] == [("dronemule plan a --x 1  # c", True),
                                          ("dronemule b", False), ("dronemule c", True)]
