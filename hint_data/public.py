"""Public exports (labels hidden) and packing releases into hostable archives.

A public export is a copy of a verified release without ``test/labels.parquet`` and
``test/truth.parquet``, with the ``label`` column dropped from ``test/triggers.parquet`` and
``label`` / ``label_name`` dropped from every snapshot, and its own manifest marked
``"public": true`` (which also records the sha256 of the source manifest). It is what a
leaderboard with hidden labels hosts.
"""

from __future__ import annotations

import pickle
import shutil
import tempfile
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq

from hint_data.archive import PackedArchive, pack_folder
from hint_data.errors import DataError
from hint_data.hashing import sha256_file
from hint_data.integrity import MANIFEST, verify_open_release, write_manifest
from hint_data.metadata import TOOL_FILES, write_tool_metadata
from hint_data.registry import archive_name
from hint_data.release import LAYOUT, Release, open_release
from hint_data.snapshots import decode_snapshot

FILES = LAYOUT["files"]
DROPPED_FILES: tuple[str, ...] = (FILES["test_labels"], FILES["test_truth"])
DROPPED_SNAPSHOT_FIELDS: tuple[str, ...] = ("label", "label_name")
DROPPED_TRIGGER_COLUMNS: tuple[str, ...] = ("label",)


def _verified(version_or_dir: str | Path) -> Release:
    release = open_release(version_or_dir)
    verify_open_release(release).raise_if_failed(
        f"Only a verified release is exported or packed: run 'hint-data get {release.version}' to replace it."
    )
    return release


def _fresh_target(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise DataError(f"{out} already exists and is not empty; expected a new folder. Choose another OUT or "
                        f"delete it first.")


def _write_triggers(src: Path, dst: Path) -> None:
    table = pq.read_table(src)
    keep = [c for c in table.column_names if c not in DROPPED_TRIGGER_COLUMNS]
    table = table.select(keep)
    metadata = dict(table.schema.metadata or {})
    metadata.pop(b"pandas", None)  # its column list would still name the dropped column
    pq.write_table(table.replace_schema_metadata(metadata), dst)


def _write_snapshot(src: Path, dst: Path) -> None:
    snap = decode_snapshot(src.read_bytes(), str(src))  # restricted unpickler; digest checked by verify
    for key in DROPPED_SNAPSHOT_FIELDS:
        snap.pop(key, None)
    dst.write_bytes(pickle.dumps(snap, protocol=5))


def _public_datacard(src: Path, dst: Path) -> None:
    text = src.read_text(encoding="utf-8")
    dst.write_text(
        text.rstrip("\n") + "\n\n## Public export\n\nThis copy hides the test labels for a leaderboard: "
        f"{', '.join(DROPPED_FILES)} are left out, test/triggers.parquet has no 'label' column and the "
        "snapshots have no 'label' or 'label_name', and the manifest withholds the seeds. Counts per class above "
        "describe the full release. Labels stay hidden only if the release was generated with a private "
        "seed: a registered version's seeds are public in schemas/versions.json.\n",
        encoding="utf-8",
    )


def _export_into(release: Release, staging: Path) -> None:
    for entry in release.manifest["files"]:
        rel = entry["path"]
        if rel in DROPPED_FILES or rel in TOOL_FILES:  # the tool metadata is made anew for what is shipped
            continue
        src, dst = release.root / rel, staging / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        if rel == FILES["test_triggers"]:
            _write_triggers(src, dst)
        elif rel.endswith(".pkl") and "/triggers/" in rel:
            _write_snapshot(src, dst)
        elif rel == FILES["datacard"]:
            _public_datacard(src, dst)
        else:
            shutil.copyfile(src, dst)
    manifest: dict[str, Any] = dict(release.manifest)
    manifest.update(
        public=True,
        # The seeds regenerate the test set and so its labels: a hidden-label copy must not carry them.
        seeds={},
        seeds_withheld=True,
        source_manifest_sha256=sha256_file(release.root / MANIFEST),
        hidden={"files": list(DROPPED_FILES), "trigger_columns": list(DROPPED_TRIGGER_COLUMNS),
                "snapshot_fields": list(DROPPED_SNAPSHOT_FIELDS)},
    )
    manifest["files"] = write_tool_metadata(staging, manifest)
    write_manifest(staging, manifest)


def export_public(version_or_dir: str | Path, out: str | Path) -> Path:
    """Write the public (label-free) copy of a verified release to the new folder ``out``; return it.

    Example::

        hint_data.export_public("mini", "hint-mini-public")
    """
    release = _verified(version_or_dir)
    out = Path(out)
    _fresh_target(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    try:
        _export_into(release, staging)
        if out.is_dir():
            out.rmdir()  # empty, checked above
        staging.replace(out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return out


def pack(version_or_dir: str | Path, out_dir: str | Path, *, public: bool = False) -> PackedArchive:
    """Write ``hint-<V>.tar.gz`` (or ``hint-<V>-public.tar.gz``) and its ``.sha256`` into ``out_dir``.

    The archive holds one folder ``hint-<V>/`` and is deterministic (same release, same bytes).

    Example::

        packed = hint_data.pack("mini", "dist/")
        print(packed.path, packed.sha256)
    """
    release = _verified(version_or_dir)
    version = release.version
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if release.public:  # already a public export: pack it as it is
        return pack_folder(release.root, f"hint-{version}", out_dir / archive_name(version, public=True))
    target = out_dir / archive_name(version, public=public)
    if not public:
        return pack_folder(release.root, f"hint-{version}", target)
    with tempfile.TemporaryDirectory(prefix=".hint-public-", dir=out_dir) as tmp:
        folder = Path(tmp) / f"hint-{version}"
        folder.mkdir()
        _export_into(release, folder)
        return pack_folder(folder, f"hint-{version}", target)
