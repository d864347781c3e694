"""Shared helpers of the hint_data tests: installing a release, a fake generator, a real HTTP server.

This module holds no tests and no fixtures (those are in tests/hint_data/conftest.py).
"""

from __future__ import annotations

import contextlib
import shutil
import socket
import ssl
import threading
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

from generator.release.options import ReleaseOptions
from hint_data.synthetic import make_release

SMALL = {"train_per_class": 2, "test_per_class": 2, "frames": 60}


def install(source: Path, root: Path, version: str = "mini") -> Path:
    """Copy a release folder into the data root ``root`` as ``hint-<version>``; return the copy."""
    target = root / f"hint-{version}"
    shutil.copytree(source, target)
    return target


class FakeGenerator:
    """Stands in for ``generator.release``: builds the synthetic release and records its calls."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, Path, ReleaseOptions]] = []
        self.fail_with: BaseException | None = None

    def build_release(self, version: str, out_dir: Path, options: ReleaseOptions) -> Path:
        """Like ``generator.release.build_release``: writes ``out_dir/hint-<version>/`` and returns it."""
        self.calls.append((version, Path(out_dir), options))
        if self.fail_with is not None:
            partial = Path(out_dir) / f".hint-{version}.partial"
            partial.mkdir(parents=True, exist_ok=True)
            (partial / "half-written.parquet").write_bytes(b"PAR1")
            raise self.fail_with
        return make_release(Path(out_dir), version=version, **SMALL)


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    root: Path
    ranges: bool
    cuts_left: int
    requests: list[tuple[str, str | None]]


class _Handler(BaseHTTPRequestHandler):
    """Serves files from ``server.root``; optionally honours Range and cuts the first transfers half way."""

    server: _Server

    def log_message(self, *args) -> None:  # keep test output quiet
        pass

    def do_GET(self) -> None:
        rng = self.headers.get("Range")
        self.server.requests.append((self.path, rng))
        path = self.server.root / self.path.lstrip("/")
        if not path.is_file():
            self.send_error(404, "not found")
            return
        data = path.read_bytes()
        start = 0
        if rng and self.server.ranges:
            start = int(rng.removeprefix("bytes=").split("-")[0])
            if start >= len(data):
                self.send_error(416, "range not satisfiable")
                return
            self.send_response(206)
            self.send_header("Content-Range", f"bytes {start}-{len(data) - 1}/{len(data)}")
        else:
            self.send_response(200)
        body = data[start:]
        self.send_header("Content-Length", str(len(body)))
        if self.server.ranges:
            self.send_header("Accept-Ranges", "bytes")
        self.end_headers()
        if self.server.cuts_left > 0 and not self.path.endswith(".sha256"):
            self.server.cuts_left -= 1
            self.wfile.write(body[: len(body) // 2])
            self.wfile.flush()
            self.close_connection = True
            return
        self.wfile.write(body)


@contextlib.contextmanager
def serve(root: Path, *, ranges: bool = True, cuts: int = 0, tls: tuple[Path, Path] | None = None,
          ) -> Iterator[_Server]:
    """Run a real HTTP server on 127.0.0.1 serving ``root`` in a thread; yields it (``.url``, ``.requests``).

    ``tls=(cert, key)`` serves HTTPS with that certificate.
    """
    server = _Server(("127.0.0.1", 0), _Handler)
    server.root, server.ranges, server.cuts_left, server.requests = Path(root), ranges, cuts, []
    scheme = "http"
    if tls is not None:
        context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
        context.load_cert_chain(*tls)
        server.socket = context.wrap_socket(server.socket, server_side=True)
        scheme = "https"
    server.url = f"{scheme}://127.0.0.1:{server.server_address[1]}"
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.02}, daemon=True)
    thread.start()
    try:
        yield server
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)


def closed_port_url(name: str = "hint-mini.tar.gz") -> str:
    """A URL on 127.0.0.1 at a port nobody listens on (connection refused)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    return f"http://127.0.0.1:{port}/{name}"


def leftovers(root: Path) -> list[str]:
    """Temporary or partial things left in the data root (there should be none after any failure)."""
    found = []
    for path in root.rglob("*"):
        if path.name.startswith((".tmp-", ".old-")) or path.suffix in (".part", ".tmp"):
            found.append(path.relative_to(root).as_posix())
    return sorted(found)
