"""Re-hash every file of a release against its ``manifest.json`` and report what differs.

A release is verified when its manifest is valid (``schemas/manifest.schema.json``), every
listed file exists with the listed size and sha256, and no unlisted file is present.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import schemas
from hint_data.errors import ChecksumError
from hint_data.release import LAYOUT, Release, open_release
from schemas.kit.sha256 import sha256_file

MANIFEST = LAYOUT["files"]["manifest"]


@dataclass(frozen=True)
class FileProblem:
    """One file that does not match the manifest."""

    path: str
    kind: str  # "mismatch" | "size" | "missing" | "extra" | "manifest"
    expected: str = ""
    found: str = ""

    def describe(self) -> str:
        """One line for a report."""
        if self.kind == "missing":
            return f"missing   {self.path}"
        if self.kind == "extra":
            return f"extra     {self.path} (not listed in manifest.json)"
        if self.kind == "manifest":
            return f"manifest  {self.found}"
        what = "sha256" if self.kind == "mismatch" else "size"
        return f"{self.kind:<9} {self.path}: {what} {self.found}, manifest says {self.expected}"


@dataclass
class VerifyReport:
    """What :func:`verify_release` found."""

    root: Path
    version: str
    public: bool
    files_checked: int = 0
    bytes_checked: int = 0
    manifest_sha256: str = ""
    problems: list[FileProblem] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when every file matched and nothing was missing or extra."""
        return not self.problems

    def by_kind(self, kind: str) -> list[FileProblem]:
        """The problems of one kind (``mismatch``, ``size``, ``missing``, ``extra``, ``manifest``)."""
        return [p for p in self.problems if p.kind == kind]

    def summary(self) -> str:
        """A short human-readable verdict."""
        if self.ok:
            return (
                f"OK: {self.files_checked} files ({self.bytes_checked / 1e6:.1f} MB) of release {self.version!r} "
                f"in {self.root} match manifest.json."
            )
        counts = {k: len(self.by_kind(k)) for k in ("mismatch", "size", "missing", "extra", "manifest")}
        parts = ", ".join(f"{n} {k}" for k, n in counts.items() if n)
        return f"FAILED: release {self.version!r} in {self.root} does not match its manifest ({parts})."

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready view."""
        return {
            "root": str(self.root), "version": self.version, "public": self.public, "ok": self.ok,
            "files_checked": self.files_checked, "bytes_checked": self.bytes_checked,
            "manifest_sha256": self.manifest_sha256,
            "problems": [p.__dict__ for p in self.problems],
        }

    def raise_if_failed(self, fix: str) -> None:
        """Raise :class:`ChecksumError` listing the first problems when the release did not verify."""
        if self.ok:
            return
        shown = "; ".join(p.describe() for p in self.problems[:5])
        more = f" (and {len(self.problems) - 5} more)" if len(self.problems) > 5 else ""
        raise ChecksumError(f"{self.summary()} {shown}{more}. {fix}")


_JSON_TYPES: dict[str, tuple[type, ...]] = {
    "string": (str,), "integer": (int,), "number": (int, float), "null": (type(None),), "boolean": (bool,),
    "object": (dict,), "array": (list,),
}
_ITEM_KEYWORDS = {"type", "pattern", "minimum", "description"}


@lru_cache(maxsize=1)
def _file_entry_check() -> Callable[[Any], bool] | None:
    """A fast yes/no check of one ``files`` entry compiled from the manifest schema (None: use jsonschema).

    jsonschema costs about 200 us per entry, which is seconds for release 1.0's ~10,000 files; the
    item schema is flat, so it is compiled into plain Python here and jsonschema is asked only about
    the entries that fail, for its exact messages.
    """
    item = schemas.load("manifest.schema.json")["properties"]["files"]["items"]
    props = item.get("properties", {})
    if set(item) - {"type", "required", "properties", "additionalProperties"} or any(
        set(spec) - _ITEM_KEYWORDS for spec in props.values()
    ):
        return None
    required = frozenset(item.get("required", ()))
    allowed = frozenset(props) if item.get("additionalProperties") is False else None
    rules = []
    for key, spec in props.items():
        kinds = spec.get("type", [])
        kinds = [kinds] if isinstance(kinds, str) else kinds
        types = tuple(t for k in kinds for t in _JSON_TYPES[k])
        pattern = re.compile(spec["pattern"]) if "pattern" in spec else None
        rules.append((key, types, "boolean" in kinds, pattern, spec.get("minimum")))

    def check(entry: Any) -> bool:
        if not isinstance(entry, dict) or not required <= entry.keys():
            return False
        if allowed is not None and not entry.keys() <= allowed:
            return False
        for key, types, bool_ok, pattern, minimum in rules:
            if key not in entry:
                continue
            value = entry[key]
            if types and (not isinstance(value, types) or (isinstance(value, bool) and not bool_ok)):
                return False
            if pattern is not None and isinstance(value, str) and not pattern.search(value):
                return False
            if minimum is not None and isinstance(value, int | float) and value < minimum:
                return False
        return True

    return check


def manifest_problems(manifest: Any) -> list[str]:
    """Schema violations of a parsed manifest (empty when valid), as ``path: message`` lines."""
    import jsonschema

    validator = jsonschema.Draft202012Validator(schemas.load("manifest.schema.json"))
    check = _file_entry_check()
    subject = manifest
    if check is not None and isinstance(manifest, dict) and isinstance(manifest.get("files"), list):
        bad = [i for i, entry in enumerate(manifest["files"]) if not check(entry)]
        subject = dict(manifest, files=[manifest["files"][i] for i in bad])
    errors = []
    for err in sorted(validator.iter_errors(subject), key=lambda e: [str(p) for p in e.absolute_path]):
        where = list(err.absolute_path)
        if subject is not manifest and len(where) >= 2 and where[0] == "files":
            where[1] = bad[where[1]]  # back to the index in the real manifest
        errors.append(f"{'/'.join(str(p) for p in where) or '(top)'}: {err.message}")
    return errors


def _walk(root: Path) -> tuple[set[str], set[str]]:
    """(regular files, links and other non-regular entries) under ``root``, as POSIX relative paths."""
    regular: set[str] = set()
    odd: set[str] = set()
    for folder, dirs, names in os.walk(root):
        base = Path(folder).relative_to(root)
        for name in dirs:
            if (Path(folder) / name).is_symlink():
                odd.add((base / name).as_posix())
        for name in names:
            rel = (base / name).as_posix()
            (odd if (Path(folder) / name).is_symlink() else regular).add(rel)
    return regular, odd


def verify_open_release(release: Release) -> VerifyReport:
    """Verify an already opened release (see :func:`verify_release`)."""
    root = release.root
    manifest = release.manifest
    report = VerifyReport(
        root=root, version=str(manifest.get("version", "?")), public=bool(manifest.get("public", False)),
        manifest_sha256=sha256_file(root / MANIFEST),
    )
    schema_errors = manifest_problems(manifest)
    if schema_errors:
        report.problems += [FileProblem(MANIFEST, "manifest", found=e) for e in schema_errors[:20]]
        return report
    regular, odd = _walk(root)
    listed: set[str] = set()
    for entry in manifest["files"]:
        rel = entry["path"]
        listed.add(rel)
        if rel not in regular:  # absent, a link, or a path that leaves the folder ('..', absolute)
            report.problems.append(FileProblem(rel, "missing"))
            continue
        path = root / rel
        size = path.stat().st_size
        if size != entry["size"]:
            report.problems.append(FileProblem(rel, "size", str(entry["size"]), str(size)))
            continue
        digest = sha256_file(path)
        report.files_checked += 1
        report.bytes_checked += size
        if digest != entry["sha256"]:
            report.problems.append(FileProblem(rel, "mismatch", entry["sha256"], digest))
    for rel in sorted((regular | odd) - listed - {MANIFEST}):
        report.problems.append(FileProblem(rel, "extra"))
    return report


def verify_release(version_or_dir: str | Path) -> VerifyReport:
    """Re-hash every file of a release (a version in the data root or a folder) against its manifest.

    Example::

        report = hint_data.verify("mini")
        assert report.ok, report.summary()
    """
    return verify_open_release(open_release(version_or_dir))


def file_entries(root: Path) -> list[dict[str, Any]]:
    """Manifest ``files`` entries (sorted path, size, sha256, Parquet row count) of every file under ``root``."""
    import pyarrow.parquet as pq

    entries = []
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        rel = path.relative_to(root).as_posix()
        if rel == MANIFEST:
            continue
        rows = pq.ParquetFile(path).metadata.num_rows if path.suffix == ".parquet" else None
        entries.append({"path": rel, "size": path.stat().st_size, "sha256": sha256_file(path), "rows": rows})
    return entries


def write_manifest(root: Path, manifest: dict[str, Any]) -> Path:
    """Write ``manifest.json`` last and atomically (temporary name, then rename); return its path."""
    target = root / MANIFEST
    tmp = root / f".{MANIFEST}.tmp"
    tmp.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    tmp.replace(target)
    return target
