"""Open a complete release folder and read its tables.

A release is complete only when its ``manifest.json`` exists (it is written last). Everything
that reads a release goes through :class:`Release`, so the file layout (``schemas/layout.json``)
is interpreted in one place.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

import schemas
from hint_data.errors import CorruptFileError, ReleaseNotFoundError, UnsupportedFormatError
from hint_data.paths import release_dir
from hint_data.registry import get_version, is_registered, unknown_version_error
from schemas.kit.params import Param, Satisfies

LAYOUT: dict[str, Any] = schemas.layout()
LABELS: tuple[str, ...] = tuple(LAYOUT["labels"])
NOISE_LEVELS: tuple[float, ...] = tuple(LAYOUT["noise_levels"])
STATE_COLUMNS: tuple[str, ...] = tuple(LAYOUT["lidar_state_columns"])
SKELETON_COLUMNS: tuple[str, ...] = tuple(
    LAYOUT["skeleton_column_format"].format(i) for i in range(LAYOUT["skeleton_columns_count"])
)


@dataclass(frozen=True)
class Release:
    """A complete release folder ``hint-<version>/``."""

    root: Path

    @cached_property
    def manifest(self) -> dict[str, Any]:
        path = self.root / LAYOUT["files"]["manifest"]
        try:
            manifest = json.loads(path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise CorruptFileError(
                f"{path} is not valid JSON ({exc}). The release is damaged: delete {self.root} and run "
                f"'hint-data get <version>' again."
            ) from None
        if not isinstance(manifest, dict) or not isinstance(manifest.get("files", []), list):
            raise CorruptFileError(
                f"{path} is not a release manifest (expected a JSON object with a 'files' list, see "
                f"schemas/manifest.schema.json). The release is damaged: delete {self.root} and run "
                f"'hint-data get <version>' again."
            )
        found = manifest.get("format_version")
        if found is not None and str(found) != LAYOUT["format_version"]:
            raise UnsupportedFormatError(
                f"{path} says release format {found!r}, but this hint-bench reads format "
                f"{LAYOUT['format_version']!r} only. Install the hint-bench version that wrote it (generator "
                f"{manifest.get('generator_version', '?')}) or get a current copy with 'hint-data get "
                f"{manifest.get('version', '<version>')} --source regenerate'."
            )
        return manifest

    @property
    def version(self) -> str:
        return str(self.manifest["version"])

    @property
    def spatial_triggers(self) -> tuple[int, ...]:
        """The spatial trigger distances (m) of this release: its registry entry's (3.0 has no 1 m trigger).

        A release of an unregistered version has the layout's (1-5 m).
        """
        if is_registered(self.version):
            return tuple(get_version(self.version).spatial_triggers)
        return tuple(int(r) for r in LAYOUT["triggers"]["spatial"])

    @property
    def public(self) -> bool:
        return bool(self.manifest.get("public", False))

    @cached_property
    def file_index(self) -> dict[str, dict[str, Any]]:
        """The manifest's file entries by POSIX path relative to the release folder."""
        files = self.manifest.get("files", [])
        return {e["path"]: e for e in files if isinstance(e, dict) and isinstance(e.get("path"), str)}

    def path(self, key: str, **fields: Any) -> Path:
        """The path of layout file ``key`` (see ``schemas/layout.json`` ``files``), formatted with ``fields``."""
        return self.root / LAYOUT["files"][key].format(**fields)

    def read_arrow(
        self, key: str, columns: list[str] | None = None, filters: list[tuple] | None = None, **fields: Any
    ) -> pa.Table:
        """Read the Parquet file ``key`` as a pyarrow Table (``filters``: pyarrow row filters)."""
        path = self.path(key, **fields)
        version = self.manifest.get("version", "<version>")
        if not path.is_file():
            raise ReleaseNotFoundError(
                f"{path} is missing from release {self.root.name}. Run 'hint-data verify {self.root}' to see what "
                f"else is missing, then 'hint-data get {version}' to fetch a complete copy."
            )
        try:
            if filters is None:  # one file: ParquetFile skips the dataset machinery (several times faster)
                with pq.ParquetFile(path) as handle:
                    return handle.read(columns=columns)
            return pq.read_table(path, columns=columns, filters=filters)
        except (pa.ArrowException, OSError) as exc:
            raise CorruptFileError(
                f"{path} is not a readable Parquet file ({exc}). Run 'hint-data verify {self.root}' and then "
                f"'hint-data get {version}' to replace the damaged release."
            ) from None

    def read_table(
        self, key: str, columns: list[str] | None = None, filters: list[tuple] | None = None, **fields: Any
    ) -> pd.DataFrame:
        """Read the Parquet file ``key`` as a pyarrow-backed DataFrame (``filters``: pyarrow row filters)."""
        return self.read_arrow(key, columns, filters, **fields).to_pandas(types_mapper=pd.ArrowDtype)

    def read_numpy_table(
        self, key: str, columns: list[str] | None = None, filters: list[tuple] | None = None, **fields: Any
    ) -> pd.DataFrame:
        """Read the Parquet file ``key`` as a DataFrame with plain numpy dtypes (fast for numeric work)."""
        return self.read_arrow(key, columns, filters, **fields).to_pandas()


VERSION_OR_PATH = Param("version_or_path", Satisfies(lambda v: isinstance(v, str | Path), "a version string, a folder "
                                                     "path or a Release", 3), caller="open_release",
                        fix="Pass a registered version such as '2.0' ('hint-data list') or a release folder.")


def open_release(version_or_path: str | Path | Release) -> Release:
    """Open a complete release given a version (looked up in the data root) or a folder path.

    An already opened :class:`Release` is returned as it is.
    """
    if isinstance(version_or_path, Release):
        return version_or_path
    VERSION_OR_PATH.check(version_or_path, TypeError)
    candidate = Path(version_or_path)
    looks_like_path = isinstance(version_or_path, Path) or "/" in str(version_or_path) or candidate.is_dir()
    root = candidate if looks_like_path else release_dir(str(version_or_path))
    if not looks_like_path and not root.is_dir() and not is_registered(str(version_or_path)):
        raise unknown_version_error(str(version_or_path))
    if not (root / LAYOUT["files"]["manifest"]).is_file():
        state = "is incomplete (no manifest.json)" if root.is_dir() else "is not there"
        raise ReleaseNotFoundError(
            f"release folder {root} {state}. Expected a complete HINT-Bench release. "
            f"Run 'hint-data get {version_or_path if not looks_like_path else '<version>'}' to download or "
            f"regenerate it."
        )
    return Release(root)
