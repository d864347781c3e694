"""``README.md`` (Hugging Face card) and ``croissant.json`` of a folder made by ``hint_data`` (a public export).

The same builders as the release writer (``schemas.kit.hfcard``, ``schemas.kit.croissant``), run on
the files the folder holds, so the metadata lists exactly what is shipped.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

from hint_data.integrity import file_entries
from hint_data.release import LAYOUT
from schemas.kit import croissant, hfcard
from schemas.kit.atomic import write_bytes_atomically

TOOL_FILES: tuple[str, ...] = (hfcard.FILE_NAME, croissant.FILE_NAME)


def _written(folder: Path, relative: str, text: str) -> dict[str, Any]:
    data = text.encode("utf-8")
    write_bytes_atomically(folder / relative, data)
    return {"path": relative, "size": len(data), "sha256": hashlib.sha256(data).hexdigest(), "rows": None}


def write_tool_metadata(folder: Path, manifest: dict[str, Any]) -> list[dict[str, Any]]:
    """Write ``folder/README.md`` from its data card, then ``folder/croissant.json`` listing every other file
    (call it before the manifest is written); return the manifest's ``files`` entries, both included."""
    import pyarrow.parquet as pq

    datacard = (folder / LAYOUT["files"]["datacard"]).read_text(encoding="utf-8")
    files = [e for e in file_entries(folder) if e["path"] not in TOOL_FILES]
    readme = hfcard.readme(datacard, [e["path"] for e in files], str(manifest["version"]),
                           bool(manifest.get("public")))
    files.append(_written(folder, hfcard.FILE_NAME, readme))
    columns = {e["path"]: [(f.name, str(f.type)) for f in pq.read_schema(folder / e["path"])]
               for e in files if e["path"].endswith(".parquet")}
    document = croissant.build(manifest, files, columns, datacard)
    files.append(_written(folder, croissant.FILE_NAME, json.dumps(document, indent=1, ensure_ascii=False) + "\n"))
    return sorted(files, key=lambda e: e["path"])
