"""The release's metadata for other tools: ``README.md`` (Hugging Face card) and ``croissant.json``.

Written after the data card and before the manifest (which lists them both); the builders are
shared with ``hint-data export-public`` (``schemas.kit.hfcard``, ``schemas.kit.croissant``).
"""

from __future__ import annotations

import json
from typing import Any

import pyarrow.parquet as pq

from generator.release.files import FileLog
from schemas.kit import croissant, hfcard


def write_metadata(log: FileLog, manifest: dict[str, Any], datacard: str) -> None:
    """Write ``README.md`` then ``croissant.json`` (which lists every file written so far, README included)."""
    paths = [e["path"] for e in log.manifest_files()]
    readme = hfcard.readme(datacard, paths, str(manifest["version"]), bool(manifest.get("public")))
    log.write_bytes(hfcard.FILE_NAME, readme.encode("utf-8"))
    files = log.manifest_files()
    columns = {e["path"]: [(f.name, str(f.type)) for f in pq.read_schema(log.root / e["path"])]
               for e in files if e["path"].endswith(".parquet")}
    document = croissant.build(manifest, files, columns, datacard)
    log.write_bytes(croissant.FILE_NAME, (json.dumps(document, indent=1, ensure_ascii=False) + "\n").encode("utf-8"))
