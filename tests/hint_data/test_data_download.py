"""Downloads against a real HTTP server on 127.0.0.1: resume, cut connections, bad bytes, bad archives."""

from __future__ import annotations

import hashlib
import io
import tarfile

import pytest
from click.testing import CliRunner

from hint_data import acquire
from hint_data.cli import cli
from hint_data.download import download, published_sha256
from hint_data.errors import ChecksumError, DownloadError, UnsafeFileError
from hint_data.public import pack
from tests.hint_data.support import closed_port_url, leftovers, serve

PAYLOAD = bytes(range(256)) * 4096  # 1 MiB


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@pytest.fixture
def site(tmp_path):
    """A folder served over HTTP with one binary file."""
    folder = tmp_path / "site"
    folder.mkdir()
    (folder / "blob.bin").write_bytes(PAYLOAD)
    return folder


@pytest.fixture
def hosted(tmp_path, mini_source):
    """The 'mini' release packed as it would be hosted: hint-mini.tar.gz and hint-mini.tar.gz.sha256."""
    return pack(mini_source, tmp_path / "site")


def test_download_streams_and_checks_sha256(site, tmp_path):
    with serve(site) as server:
        out = download(f"{server.url}/blob.bin", tmp_path / "dl" / "blob.bin", _sha(PAYLOAD), progress=False)
    assert out.read_bytes() == PAYLOAD
    assert not (tmp_path / "dl" / "blob.bin.part").exists()


def test_cut_connection_resumes_with_range(site, tmp_path):
    with serve(site, ranges=True, cuts=1) as server:
        out = download(f"{server.url}/blob.bin", tmp_path / "blob.bin", _sha(PAYLOAD), progress=False, backoff=0)
        ranges = [r for _, r in server.requests]
    assert out.read_bytes() == PAYLOAD
    assert ranges[0] is None
    assert ranges[1] == f"bytes={len(PAYLOAD) // 2}-", "the second request resumes where the first stopped"


def test_cut_connection_without_range_support_restarts_cleanly(site, tmp_path):
    with serve(site, ranges=False, cuts=1) as server:
        out = download(f"{server.url}/blob.bin", tmp_path / "blob.bin", _sha(PAYLOAD), progress=False, backoff=0)
        assert len(server.requests) == 2
    assert out.read_bytes() == PAYLOAD


def test_connection_cut_every_time_fails_and_keeps_nothing_without_ranges(site, tmp_path):
    with serve(site, ranges=False, cuts=10) as server, pytest.raises(DownloadError) as err:
        download(f"{server.url}/blob.bin", tmp_path / "blob.bin", _sha(PAYLOAD), progress=False, retries=2, backoff=0)
    assert "after 2 attempt(s)" in str(err.value) and "Nothing was kept" in str(err.value)
    assert list(tmp_path.glob("blob.bin*")) == []


def test_partial_download_is_resumed_by_a_later_call(site, tmp_path):
    with serve(site, ranges=True, cuts=10) as server:
        url = f"{server.url}/blob.bin"
        with pytest.raises(DownloadError) as err:
            download(url, tmp_path / "blob.bin", _sha(PAYLOAD), progress=False, retries=1)
        assert "resumes from there" in str(err.value)
        kept = (tmp_path / "blob.bin.part").stat().st_size
        assert 0 < kept < len(PAYLOAD)
        server.cuts_left = 0
        out = download(url, tmp_path / "blob.bin", _sha(PAYLOAD), progress=False)
        assert server.requests[-1][1] == f"bytes={kept}-"
    assert out.read_bytes() == PAYLOAD
    assert not (tmp_path / "blob.bin.part").exists() and not (tmp_path / "blob.bin.part.json").exists()


def test_partial_file_of_another_url_is_not_resumed(site, tmp_path):
    (tmp_path / "blob.bin.part").write_bytes(b"garbage from another download")
    with serve(site, ranges=True) as server:
        out = download(f"{server.url}/blob.bin", tmp_path / "blob.bin", _sha(PAYLOAD), progress=False)
        assert server.requests[0][1] is None
    assert out.read_bytes() == PAYLOAD


def test_one_changed_byte_deletes_the_file_and_says_so(site, tmp_path):
    broken = bytearray(PAYLOAD)
    broken[1000] ^= 0xFF
    (site / "blob.bin").write_bytes(bytes(broken))
    with serve(site) as server, pytest.raises(ChecksumError) as err:
        download(f"{server.url}/blob.bin", tmp_path / "blob.bin", _sha(PAYLOAD), progress=False,
                 digest_source="--sha256")
    assert "It was deleted" in str(err.value) and _sha(PAYLOAD) in str(err.value)
    assert list(tmp_path.glob("blob.bin*")) == []


def test_unreachable_mirror_is_a_clear_error(tmp_path):
    url = closed_port_url("blob.bin")
    with pytest.raises(DownloadError) as err:
        download(url, tmp_path / "blob.bin", _sha(PAYLOAD), progress=False, backoff=0)
    assert url in str(err.value) and "refused" in str(err.value).lower()


def test_http_404_is_a_clear_error(site, tmp_path):
    with serve(site) as server, pytest.raises(DownloadError, match="HTTP 404"):
        download(f"{server.url}/missing.bin", tmp_path / "x", _sha(PAYLOAD), progress=False)


def test_published_sha256_file_is_read_beside_the_url(site):
    (site / "blob.bin.sha256").write_text(f"{_sha(PAYLOAD)}  blob.bin\n")
    with serve(site) as server:
        assert published_sha256(f"{server.url}/blob.bin") == _sha(PAYLOAD)


def test_no_digest_means_no_download(site):
    with serve(site) as server, pytest.raises(ChecksumError, match="Without a digest"):
        published_sha256(f"{server.url}/blob.bin")


def test_get_from_url_installs_a_verified_release(hosted, hint_data_home):
    with serve(hosted.path.parent) as server:
        result = acquire.obtain("mini", url=f"{server.url}/{hosted.path.name}", progress=False)
    assert result.how == "download" and result.report.ok
    assert (hint_data_home / "hint-mini" / "manifest.json").is_file()
    assert leftovers(hint_data_home) == []
    assert not (hint_data_home / ".incoming" / hosted.path.name).exists()


def test_get_from_file_url(hosted, hint_data_home):
    result = acquire.obtain("mini", url=hosted.path.as_uri(), sha256=hosted.sha256, progress=False)
    assert result.report.ok and result.path == hint_data_home / "hint-mini"


def test_get_with_wrong_sha256_installs_nothing(hosted, hint_data_home):
    with pytest.raises(ChecksumError, match="deleted"):
        acquire.obtain("mini", url=hosted.path.as_uri(), sha256="0" * 64, progress=False)
    assert not (hint_data_home / "hint-mini").exists()
    assert leftovers(hint_data_home) == []


def _tar_gz(members: list[tuple[tarfile.TarInfo, bytes | None]]) -> bytes:
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz") as tar:
        for info, data in members:
            tar.addfile(info, io.BytesIO(data) if data is not None else None)
    return buffer.getvalue()


def _file(name: str, data: bytes = b"x") -> tuple[tarfile.TarInfo, bytes]:
    info = tarfile.TarInfo(name)
    info.size = len(data)
    return info, data


def test_archive_with_parent_member_is_refused_before_anything_is_written(tmp_path, hint_data_home):
    site = tmp_path / "site"
    site.mkdir()
    data = _tar_gz([_file("hint-mini/manifest.json", b"{}"), _file("hint-mini/../../escaped.txt", b"owned")])
    (site / "hint-mini.tar.gz").write_bytes(data)
    with serve(site) as server, pytest.raises(UnsafeFileError, match="outside the target"):
        acquire.obtain("mini", url=f"{server.url}/hint-mini.tar.gz", sha256=_sha(data), progress=False)
    assert not list(tmp_path.rglob("escaped.txt")) and not list(hint_data_home.parent.rglob("escaped.txt"))
    assert not (hint_data_home / "hint-mini").exists()
    assert leftovers(hint_data_home) == []


def test_cli_get_url_reports_cut_connection_recovery(hosted, hint_data_home):
    with serve(hosted.path.parent, ranges=True, cuts=1) as server:
        result = CliRunner().invoke(cli, ["get", "mini", "--url", f"{server.url}/{hosted.path.name}", "--no-progress"])
    assert result.exit_code == 0, result.output
    assert "downloaded" in result.output and str(hint_data_home / "hint-mini") in result.output


def test_cli_get_unreachable_url_exits_1(hint_data_home):
    url = closed_port_url()
    result = CliRunner().invoke(cli, ["get", "mini", "--url", url, "--sha256", "a" * 64, "--no-progress"])
    assert result.exit_code == 1
    assert "could not download" in result.output and "--source regenerate" in result.output
    assert not (hint_data_home / "hint-mini").exists()


def _with_mirrors(monkeypatch, mirrors: list[str], archive_sha256: str) -> None:
    """Pretend the registry lists ``mirrors`` for 'mini' (the real registry has no hosting yet)."""
    from hint_data import registry

    info = registry.get_version("mini")
    hosted_info = registry.VersionInfo(**{**info.__dict__, "mirrors": tuple(mirrors),
                                          "archive_sha256": archive_sha256})
    monkeypatch.setattr(acquire, "get_version", lambda v: hosted_info if v == "mini" else registry.get_version(v))


def test_registry_mirrors_are_tried_in_order(monkeypatch, hosted, hint_data_home):
    with serve(hosted.path.parent) as server:
        _with_mirrors(monkeypatch, [closed_port_url(), f"{server.url}/{hosted.path.name}"], hosted.sha256)
        result = acquire.obtain("mini", source="download", progress=False)
    assert result.how == "download" and server.url in result.detail and result.report.ok
    assert leftovers(hint_data_home) == []


def test_auto_falls_back_to_regeneration_when_every_mirror_fails(monkeypatch, hosted, fake_generator,
                                                                 hint_data_home):
    with serve(hosted.path.parent) as server:
        _with_mirrors(monkeypatch, [closed_port_url(), f"{server.url}/{hosted.path.name}"], "e" * 64)
        result = acquire.obtain("mini", progress=False)
    assert result.how == "regenerate" and len(fake_generator.calls) == 1
    failures = [n for n in result.notes if n.startswith("mirror failed")]
    assert len(failures) == 2 and "refused" in failures[0].lower() and "sha256" in failures[1]
    assert leftovers(hint_data_home) == []


def test_download_source_reports_every_failed_mirror(monkeypatch, hint_data_home):
    _with_mirrors(monkeypatch, [closed_port_url("a.tar.gz"), closed_port_url("b.tar.gz")], "e" * 64)
    result = CliRunner().invoke(cli, ["get", "mini", "--source", "download", "--no-progress"])
    assert result.exit_code == 1
    assert "a.tar.gz" in result.output and "b.tar.gz" in result.output and "--source regenerate" in result.output
    assert not (hint_data_home / "hint-mini").exists()


def test_download_interrupted_by_ctrl_c_resumes_on_the_next_call(site, tmp_path, monkeypatch):
    from hint_data import download as module

    def interrupt(self, n):
        raise KeyboardInterrupt

    with serve(site, ranges=True) as server:
        url = f"{server.url}/blob.bin"
        with monkeypatch.context() as patch:
            patch.setattr(module._Progress, "update", interrupt)
            with pytest.raises(KeyboardInterrupt):
                download(url, tmp_path / "blob.bin", _sha(PAYLOAD), progress=False)
        kept = (tmp_path / "blob.bin.part").stat().st_size
        assert 0 < kept < len(PAYLOAD)
        out = download(url, tmp_path / "blob.bin", _sha(PAYLOAD), progress=False)
        assert server.requests[-1][1] == f"bytes={kept}-"
    assert out.read_bytes() == PAYLOAD


def test_cli_get_with_a_mismatching_digest_exits_1_and_deletes_the_file(hosted, hint_data_home):
    with serve(hosted.path.parent) as server:
        result = CliRunner().invoke(cli, ["get", "mini", "--url", f"{server.url}/{hosted.path.name}",
                                          "--sha256", "0" * 64, "--no-progress"])
    assert result.exit_code == 1
    assert "It was deleted and nothing was extracted" in result.output and "--sha256" in result.output
    assert not (hint_data_home / "hint-mini").exists() and leftovers(hint_data_home) == []
    assert list((hint_data_home / ".incoming").iterdir()) == []


def test_https_download_checks_the_certificate(site, tmp_path, self_signed_cert, monkeypatch):
    with serve(site, tls=self_signed_cert) as server:
        url = f"{server.url}/blob.bin"
        with pytest.raises(DownloadError, match="SSL_CERT_FILE"):
            download(url, tmp_path / "blob.bin", _sha(PAYLOAD), progress=False)
        monkeypatch.setenv("SSL_CERT_FILE", str(self_signed_cert[0]))  # trust it, as a private CA would be
        out = download(url, tmp_path / "blob.bin", _sha(PAYLOAD), progress=False)
    assert out.read_bytes() == PAYLOAD
