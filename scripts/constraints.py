"""Write ``constraints.txt``: the exact versions, in this environment, of every distribution
dronemule needs (its dependencies and those of all its extras, transitively).

``make setup`` installs with ``pip install -c constraints.txt``, so every machine gets the same
numpy, OR-Tools, matplotlib... and so the same figures and the same deterministic OR-Tools
visiting order; ``pyproject.toml`` keeps the lower bounds. Run after a deliberate upgrade in
the project's venv (``.venv/bin/python scripts/constraints.py``) and commit the file. Unlike
``pip freeze`` it leaves out the project itself and whatever else happens to be installed.
"""

from __future__ import annotations

import sys
import tomllib
from importlib import metadata
from pathlib import Path

from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parent.parent
HEADER = """\
# Exact versions of everything dronemule and its extras need (transitively), used by
# `make setup` (pip install -c constraints.txt ...) so that installs, figures and the
# deterministic OR-Tools order are the same on every machine. Lower bounds: pyproject.toml.
# Regenerate after a deliberate upgrade: .venv/bin/python scripts/constraints.py
"""


def _applies(req: Requirement, extras: set[str]) -> bool:
    """Whether ``req``'s environment marker holds here for any of ``extras`` (or none)."""
    if req.marker is None:
        return True
    env = dict(default_environment())
    return any(req.marker.evaluate({**env, "extra": e}) for e in extras | {""})


def closure(reqs: list[Requirement]) -> dict[str, metadata.Distribution]:
    """Every installed distribution ``reqs`` need, by canonical name (missing ones: error)."""
    seen: dict[str, set[str]] = {}
    found: dict[str, metadata.Distribution] = {}
    todo = list(reqs)
    while todo:
        req = todo.pop()
        name = canonicalize_name(req.name)
        extras = {canonicalize_name(e) for e in req.extras}
        if name in seen and extras <= seen[name]:
            continue
        seen.setdefault(name, set()).update(extras)
        try:
            dist = found.get(name) or metadata.distribution(req.name)
        except metadata.PackageNotFoundError:
            sys.exit(f"error: {req.name} is needed but not installed (run make setup first)")
        found[name] = dist
        for raw in dist.requires or []:
            sub = Requirement(raw)
            if _applies(sub, seen[name]):
                todo.append(sub)
    return found


def project_requirements(pyproject: Path = ROOT / "pyproject.toml") -> list[Requirement]:
    """The default dependencies and those of every optional extra of the project."""
    proj = tomllib.loads(pyproject.read_text(encoding="utf-8"))["project"]
    name = canonicalize_name(proj["name"])
    raw = list(proj.get("dependencies", []))
    for deps in proj.get("optional-dependencies", {}).values():
        raw += deps
    reqs = [Requirement(r) for r in raw]
    return [r for r in reqs if canonicalize_name(r.name) != name]   # self-referencing extras


def main() -> int:
    """Write ``constraints.txt`` at the top of the repository; print the number of pins."""
    dists = closure(project_requirements())
    lines = [f"{d.metadata['Name']}=={d.version}" for d in dists.values()]
    lines.sort(key=str.lower)
    out = ROOT / "constraints.txt"
    out.write_text(HEADER + "\n".join(lines) + "\n", encoding="utf-8")
    print(f"{out}: {len(lines)} pins")
    return 0


if __name__ == "__main__":
    sys.exit(main())
