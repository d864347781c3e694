"""Deterministic packing, safe extraction and the public export."""

from __future__ import annotations

import io
import json
import tarfile

import pandas as pd
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner

import hint_data
from hint_data.archive import safe_extract
from hint_data.cli import cli
from hint_data.errors import ChecksumError, DataError, LabelsHiddenError, UnsafeFileError
from hint_data.integrity import verify_release
from hint_data.public import export_public, pack
from tests.hint_data.support import install


def test_packing_twice_gives_the_same_bytes(mini_source, tmp_path):
    first = pack(mini_source, tmp_path / "a")
    second = pack(mini_source, tmp_path / "b")
    assert first.path.name == "hint-mini.tar.gz"
    assert first.path.read_bytes() == second.path.read_bytes()
    assert first.sha256_path.read_text() == f"{first.sha256}  hint-mini.tar.gz\n"


def test_archive_members_are_sorted_with_fixed_metadata(mini_source, tmp_path):
    packed = pack(mini_source, tmp_path)
    with tarfile.open(packed.path) as tar:
        members = tar.getmembers()
    names = [m.name for m in members]
    assert names[0] == "hint-mini" and names[1:] == sorted(names[1:])
    assert {(m.mtime, m.uid, m.gid, m.uname, m.gname) for m in members} == {(0, 0, 0, "", "")}
    assert "hint-mini/manifest.json" in names


def test_pack_then_extract_round_trips(mini_source, tmp_path):
    packed = pack(mini_source, tmp_path / "dist")
    root = safe_extract(packed.path, tmp_path / "out", "hint-mini")
    assert verify_release(root).ok


def _archive(tmp_path, *infos: tarfile.TarInfo):
    path = tmp_path / "evil.tar.gz"
    with tarfile.open(path, "w:gz") as tar:
        for info in infos:
            tar.addfile(info, io.BytesIO(b"x" * info.size) if info.isfile() else None)
    return path


def _member(name: str, kind: bytes = tarfile.REGTYPE, link: str = "") -> tarfile.TarInfo:
    info = tarfile.TarInfo(name)
    info.type = kind
    info.linkname = link
    info.size = 1 if kind == tarfile.REGTYPE else 0
    return info


@pytest.mark.parametrize(
    ("member", "message"),
    [
        (_member("hint-mini/../../etc/evil"), "outside the target"),
        (_member("/etc/evil"), "absolute path"),
        (_member("hint-mini/link", tarfile.SYMTYPE, "/etc/passwd"), "is a link"),
        (_member("hint-mini/hard", tarfile.LNKTYPE, "hint-mini/a"), "is a link"),
        (_member("hint-mini/dev", tarfile.CHRTYPE), "device"),
        (_member("other/file"), "outside the top folder"),
    ],
    ids=["dotdot", "absolute", "symlink", "hardlink", "device", "foreign-top"],
)
def test_unsafe_members_are_refused_and_nothing_is_written(tmp_path, member, message):
    path = _archive(tmp_path, _member("hint-mini/a"), member)
    target = tmp_path / "target"
    with pytest.raises(UnsafeFileError, match=message):
        safe_extract(path, target, "hint-mini")
    assert not target.exists()


def test_corrupt_archive_is_a_clear_error(tmp_path):
    path = tmp_path / "broken.tar.gz"
    path.write_bytes(b"\x1f\x8b not really gzip")
    with pytest.raises(DataError, match=r"not a readable \.tar\.gz"):
        safe_extract(path, tmp_path / "t", "hint-mini")


def test_pack_refuses_a_damaged_release(mini_source, tmp_path):
    copy = install(mini_source, tmp_path / "copy")
    (copy / "DATACARD.md").write_text("changed\n")
    with pytest.raises(ChecksumError, match="does not match its manifest"):
        pack(copy, tmp_path / "dist")
    assert not (tmp_path / "dist" / "hint-mini.tar.gz").exists()


def test_export_public_holds_only_the_test_inputs_the_card_and_the_manifest(mini_source, tmp_path):
    """docs/design.md section 11: no labels, truth, trigger table, snapshots (nor the training tables)."""
    out = export_public(mini_source, tmp_path / "public")
    shipped = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    inputs = {f"test/noise-{s:.2f}/{m}.parquet" for s in (0.0, 0.05, 0.1) for m in ("lidar", "skeleton")}
    assert shipped - {"README.md", "croissant.json"} == inputs | {"DATACARD.md", "manifest.json"}
    for rel in inputs:  # the inputs themselves are the release's, byte for byte, and carry no label column
        assert (out / rel).read_bytes() == (mini_source / rel).read_bytes()
        assert "label" not in pq.read_schema(out / rel).names
    report = verify_release(out)
    assert report.ok and report.public
    assert "Public export" in (out / "DATACARD.md").read_text()
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["seeds"] == {} and manifest["seeds_withheld"] is True  # seeds regenerate the labels
    assert {e["path"] for e in manifest["files"]} == shipped - {"manifest.json"}
    assert "test/triggers.parquet" in manifest["hidden"]["files"]
    with pytest.raises(LabelsHiddenError, match="public export"):
        hint_data.load_test_labels(out)
    with pytest.raises(LabelsHiddenError):
        hint_data.load_truth(out)


def test_export_public_refuses_a_non_empty_target(mini_source, tmp_path):
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "x").write_text("keep me")
    with pytest.raises(DataError, match="not empty"):
        export_public(mini_source, tmp_path / "busy")
    assert (tmp_path / "busy" / "x").read_text() == "keep me"


def test_pack_public_archive(mini_source, tmp_path):
    packed = pack(mini_source, tmp_path, public=True)
    assert packed.path.name == "hint-mini-public.tar.gz"
    with tarfile.open(packed.path) as tar:
        names = set(tar.getnames())
    assert "hint-mini/test/labels.parquet" not in names and "hint-mini/test/truth.parquet" not in names
    assert "hint-mini/test/triggers.parquet" not in names and "hint-mini/test/noise-0.00/lidar.parquet" in names
    assert pack(mini_source, tmp_path / "again", public=True).sha256 == packed.sha256


def test_cli_pack_and_export_public(mini_source, tmp_path):
    runner = CliRunner()
    result = runner.invoke(cli, ["pack", str(mini_source), str(tmp_path / "dist")])
    assert result.exit_code == 0, result.output
    assert "hint-mini.tar.gz" in result.output and "sha256 " in result.output
    result = runner.invoke(cli, ["export-public", str(mini_source), str(tmp_path / "pub")])
    assert result.exit_code == 0, result.output
    assert not (tmp_path / "pub" / "test/triggers.parquet").exists()
    assert "label" not in pd.read_parquet(tmp_path / "pub" / "test/noise-0.00/lidar.parquet").columns
    result = runner.invoke(cli, ["export-public", str(mini_source), str(tmp_path / "pub")])
    assert result.exit_code == 1 and "not empty" in result.output
