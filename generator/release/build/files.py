"""Atomic file writes that also record each file's size and sha256 for the manifest."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from generator.release.build.memory import give_back
from schemas.kit.atomic import write_atomically, write_bytes_atomically
from schemas.kit.sha256 import sha256_bytes, sha256_file


@dataclass
class FileLog:
    """Files written into a release folder: ``{relative path: manifest entry}``."""

    root: Path
    entries: dict[str, dict[str, Any]] = field(default_factory=dict)

    def write_bytes(self, relative: str, data: bytes, rows: int | None = None,
                    sha256: str | None = None) -> dict[str, Any]:
        """Write ``data`` to ``root/relative`` through a temporary name, record it (``sha256`` if known) and
        return its manifest entry."""
        write_bytes_atomically(self.root / relative, data)
        digest = sha256 or sha256_bytes(data)
        self.entries[relative] = {"path": relative, "size": len(data), "sha256": digest, "rows": rows}
        return self.entries[relative]

    def write_table(self, relative: str, table: pa.Table, metadata: dict[str, str]) -> None:
        """Write ``table`` as one Parquet row group with ``metadata`` merged into its key-value metadata."""
        self.write_row_groups(relative, [table], metadata)

    def write_row_groups(self, relative: str, row_groups: Iterable[pa.Table], metadata: dict[str, str]) -> None:
        """Write one Parquet file from ``row_groups`` (tables of one schema, one row group each), streamed to
        disk through a temporary name: only the row group at hand is in memory.

        A single table gives the same bytes as ``pq.write_table`` of it (for up to 2**20 rows), so
        releases small enough for one row group per file are what the in-memory writer made.
        """
        rows = 0

        def write(tmp: Path) -> None:
            nonlocal rows
            writer = None
            try:
                for table in row_groups:
                    if writer is None:
                        meta = dict(table.schema.metadata or {})
                        meta.update({k.encode(): v.encode() for k, v in metadata.items()})
                        schema = table.schema.with_metadata(meta)
                        # Dictionary encoding only pays for the string columns; trying it on 135 float columns
                        # is slow.
                        strings = [f.name for f in schema if pa.types.is_string(f.type)]
                        writer = pq.ParquetWriter(tmp, schema, compression="zstd", use_dictionary=strings)
                    writer.write_table(table)  # its schema must match the first's (metadata aside)
                    rows += table.num_rows
                    del table  # before the next row group is built: one row group in memory, not two
            finally:
                if writer is not None:
                    writer.close()
                give_back()  # the freed row groups' pages: the footprint is one row group, not the high-water mark
            if writer is None:
                raise ValueError(f"no rows for {relative}")

        path = write_atomically(self.root / relative, write)
        self.entries[relative] = {"path": relative, "size": path.stat().st_size, "sha256": sha256_file(path),
                                  "rows": rows}

    def manifest_files(self) -> list[dict[str, Any]]:
        """Manifest ``files`` entries, sorted by path."""
        return [self.entries[k] for k in sorted(self.entries)]
