"""JSON documents shared by every HINT-Bench package: the release layout, the versions and the JSON Schemas.

:mod:`schemas.registry` is the one reader of ``versions.json`` (checked against ``versions.schema.json``).
The subpackage :mod:`schemas.kit` holds the few code helpers every package shares (see its docstring).

This is a data package (it ships inside the wheel). Any package may read it: it imports
nothing of the project, so it does not bend the dependency direction of docs/design.md section 1.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

SCHEMA_DIR = Path(__file__).resolve().parent


def path(name: str) -> Path:
    """Return the path of the shipped document ``name`` (for example ``"layout.json"``)."""
    found = SCHEMA_DIR / name
    if not found.is_file():
        known = sorted(p.name for p in SCHEMA_DIR.glob("*.json"))
        raise FileNotFoundError(f"schemas/{name} is not shipped; known documents: {', '.join(known)}")
    return found


@cache
def load(name: str) -> dict[str, Any]:
    """Load and cache the JSON document ``name``."""
    return json.loads(path(name).read_text(encoding="utf-8"))


def layout() -> dict[str, Any]:
    """The release layout (labels, noise levels, triggers, columns, file names)."""
    return load("layout.json")
