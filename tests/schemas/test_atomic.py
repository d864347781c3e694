"""The atomic writer: a failed write leaves the old file and no temporary file behind."""

from __future__ import annotations

import pytest

from schemas.kit.atomic import write_atomically, write_bytes_atomically


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "sub" / "result.csv"
    write_bytes_atomically(target, "old\n")

    def explode(tmp):
        tmp.write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        write_atomically(target, explode)
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in target.parent.iterdir()) == ["result.csv"]


def test_the_temporary_name_keeps_the_suffix(tmp_path):
    seen = []
    write_atomically(tmp_path / "fig.png", lambda tmp: (seen.append(tmp.suffix), tmp.write_bytes(b"x")))
    assert seen == [".png"] and (tmp_path / "fig.png").read_bytes() == b"x"


@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_a_new_file_gets_the_mode_of_a_plain_open_not_a_private_temporary(tmp_path, umask):
    import os

    from schemas.kit.atomic import write_files_atomically

    old = os.umask(umask)
    try:
        one = write_bytes_atomically(tmp_path / "one.json", "{}")
        (two,) = write_files_atomically({tmp_path / "two.csv": "a\n"})
    finally:
        os.umask(old)
    for path in (one, two):
        assert path.stat().st_mode & 0o777 == 0o666 & ~umask, oct(path.stat().st_mode)


def test_an_overwritten_file_keeps_its_mode(tmp_path):
    target = tmp_path / "kept.csv"
    target.write_text("old\n")
    target.chmod(0o640)
    write_bytes_atomically(target, "new\n")
    assert target.read_text() == "new\n" and target.stat().st_mode & 0o777 == 0o640
