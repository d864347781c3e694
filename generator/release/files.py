"""Atomic file writes that also record each file's size and sha256 for the manifest."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from schemas.kit.atomic import write_bytes_atomically


@dataclass
class FileLog:
    """Files written into a release folder: ``{relative path: manifest entry}``."""

    root: Path
    entries: dict[str, dict[str, Any]] = field(default_factory=dict)

    def write_bytes(self, relative: str, data: bytes, rows: int | None = None, sha256: str | None = None) -> None:
        """Write ``data`` to ``root/relative`` through a temporary name and record it (``sha256`` if known)."""
        write_bytes_atomically(self.root / relative, data)
        digest = sha256 or hashlib.sha256(data).hexdigest()
        self.entries[relative] = {"path": relative, "size": len(data), "sha256": digest, "rows": rows}

    def write_table(self, relative: str, table: pa.Table, metadata: dict[str, str]) -> None:
        """Write ``table`` as Parquet with ``metadata`` merged into its key-value metadata."""
        meta = dict(table.schema.metadata or {})
        meta.update({k.encode(): v.encode() for k, v in metadata.items()})
        sink = pa.BufferOutputStream()
        # Dictionary encoding only pays for the string columns; trying it on 135 float columns is slow.
        strings = [f.name for f in table.schema if pa.types.is_string(f.type)]
        pq.write_table(table.replace_schema_metadata(meta), sink, compression="zstd", use_dictionary=strings)
        self.write_bytes(relative, sink.getvalue().to_pybytes(), rows=table.num_rows)

    def manifest_files(self) -> list[dict[str, Any]]:
        """Manifest ``files`` entries, sorted by path."""
        return [self.entries[k] for k in sorted(self.entries)]
