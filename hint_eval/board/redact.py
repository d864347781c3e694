"""Keep the server's paths out of what a team sees.

The validator names files by path (``/srv/board-storage/submissions/<id>/predictions.parquet``);
a team uploaded a file and should see only that file's name. :func:`redact` rewrites every
string in a problems document or an error message with a table of ``path -> shown`` pairs,
longest path first, so a file inside a folder is rewritten before the folder is.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any


def submission_paths(predictions: str, meta: str | None, bundle: str) -> dict[str, str]:
    """How the paths a job knows are shown: the uploaded file by its name, its folder not at all, the bundle by role."""
    file = Path(predictions)
    table = {str(file): file.name, str(file.parent) + "/": "", str(file.parent): "the submission",
             str(Path(bundle)): "the scoring bundle"}
    if meta:
        table[str(Path(meta))] = "meta.json"
    return table


def redact(value: Any, paths: Mapping[str, str]) -> Any:
    """``value`` (a string, or lists and dicts of them) with every path of ``paths`` replaced by what it shows."""
    if isinstance(value, str):
        for path in sorted(paths, key=len, reverse=True):
            if path and path in value:
                value = value.replace(path, paths[path])
        return value
    if isinstance(value, dict):
        return {key: redact(item, paths) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [redact(item, paths) for item in value]
    return value
