"""``README.md`` (Hugging Face card) and ``croissant.json`` of a folder made by ``hint_data`` (a public export).

The builders are the release writer's (:mod:`generator.release.card.metadata`, imported lazily:
the third ``hint_data -> generator`` path beside regeneration and the audit), run on the files the
folder holds, so the metadata lists exactly what is shipped and its code exists once.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hint_data.integrity import file_entries
from hint_data.release import LAYOUT
from schemas.kit.atomic import write_bytes_atomically
from schemas.kit.sha256 import sha256_bytes


def _written(folder: Path, relative: str, data: bytes) -> dict[str, Any]:
    write_bytes_atomically(folder / relative, data)
    return {"path": relative, "size": len(data), "sha256": sha256_bytes(data), "rows": None}


def write_tool_metadata(folder: Path, manifest: dict[str, Any]) -> list[dict[str, Any]]:
    """Write ``folder/README.md`` from its data card, then ``folder/croissant.json`` listing every other file
    (call it before the manifest is written); return the manifest's ``files`` entries, both included."""
    from generator.release.card.metadata import TOOL_FILES
    from generator.release.card.metadata import write_tool_metadata as write

    datacard = (folder / LAYOUT["files"]["datacard"]).read_text(encoding="utf-8")
    files = [e for e in file_entries(folder) if e["path"] not in TOOL_FILES]
    written = write(folder, manifest, datacard, files, lambda relative, data: _written(folder, relative, data))
    return sorted(written, key=lambda e: e["path"])
