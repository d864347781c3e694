"""Fixtures of the hint_data tests: a small 'mini' release, a fake generator, a TLS certificate.

Helpers that are not fixtures (install, serve, leftovers, ...) are in tests/hint_data/support.py.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import types
from pathlib import Path

import pytest

from generator.release.options import ReleaseOptions
from hint_data.synthetic import make_release
from tests.hint_data.support import SMALL, FakeGenerator, install


@pytest.fixture(scope="session")
def mini_source(tmp_path_factory) -> Path:
    """A tiny release whose manifest says version 'mini' (outside the data root; copy before changing)."""
    return make_release(tmp_path_factory.mktemp("mini-src"), version="mini", **SMALL)


@pytest.fixture
def mini_installed(mini_source, hint_data_home) -> Path:
    """The 'mini' release copied into this test's data root."""
    return install(mini_source, hint_data_home)


@pytest.fixture
def fake_generator(monkeypatch) -> FakeGenerator:
    """Replace ``generator.release`` (imported lazily by the regenerate path) with :class:`FakeGenerator`."""
    fake = FakeGenerator()
    module = types.ModuleType("generator.release")
    module.ReleaseOptions, module.build_release = ReleaseOptions, fake.build_release
    monkeypatch.setitem(sys.modules, "generator.release", module)
    return fake


@pytest.fixture(scope="session")
def self_signed_cert(tmp_path_factory) -> tuple[Path, Path]:
    """A throw-away certificate for 127.0.0.1 made with the openssl command (skips where it is missing)."""
    if shutil.which("openssl") is None:
        pytest.skip("the openssl command is not installed")
    folder = tmp_path_factory.mktemp("tls")
    cert, key = folder / "cert.pem", folder / "key.pem"
    subprocess.run(
        ["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", str(key), "-out", str(cert),
         "-days", "2", "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1"],
        check=True, capture_output=True, timeout=60,
    )
    return cert, key
