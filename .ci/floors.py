"""Print the oldest versions mjflex supports as pip constraints, read from pyproject.toml.

Every ``name>=X`` in ``[project].dependencies`` and in the optional extras becomes
``name==X``, so the floors are tested exactly as declared and this list can never drift from
``pyproject.toml``. Usage (stdlib only, Python >= 3.11):

    python .ci/floors.py > floors.txt && pip install -e '.[test]' -c floors.txt && pytest

A requirement without a ``>=`` floor is an error: every declared dependency must have one.
"""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

PYPROJECT = Path(__file__).resolve().parent.parent / "pyproject.toml"
# name, optional [extras], then the version clauses (anything up to an environment marker)
REQUIREMENT = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*(\[[^\]]*\])?\s*([^;]*)")


def floors(pyproject: Path = PYPROJECT) -> dict[str, str]:
    project = tomllib.loads(pyproject.read_text(encoding="utf-8"))["project"]
    requirements = list(project.get("dependencies", []))
    for extra in project.get("optional-dependencies", {}).values():
        requirements.extend(extra)
    found: dict[str, str] = {}
    for requirement in requirements:
        match = REQUIREMENT.match(requirement)
        if match is None:
            raise SystemExit(f"floors.py: cannot parse requirement {requirement!r}")
        name = re.sub(r"[-_.]+", "-", match.group(1)).lower()
        clauses = [c.strip() for c in match.group(3).split(",") if c.strip()]
        lows = [c[2:].strip() for c in clauses if c.startswith(">=")]
        if len(lows) != 1:
            raise SystemExit(f"floors.py: {requirement!r} needs exactly one '>=' floor")
        if found.setdefault(name, lows[0]) != lows[0]:
            raise SystemExit(f"floors.py: {name} has two floors, {found[name]} and {lows[0]}")
    return found


def main() -> None:
    for name, version in sorted(floors().items()):
        sys.stdout.write(f"{name}=={version}\n")


if __name__ == "__main__":
    main()
