"""Headless Chromium for the page tests (tests/hint_eval/test_html_chromium.py and the served board's page test).

Chromium comes from the system's packages: ``tests/system_setup.sh`` installs it (``make test``
runs that first). Without it :func:`run_chromium` fails the test with that instruction; it never
skips quietly.
"""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--hide-scrollbars"]


def run_chromium(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    """Run headless Chromium with ``args`` and a fresh profile under ``tmp_path``; fail the test if it is missing."""
    if not CHROMIUM.is_file():
        pytest.fail(f"{CHROMIUM} is missing: run 'bash tests/system_setup.sh' (installs Debian's chromium with "
                    "apt-get) before the test suite; 'make test' does it.")
    profile = tmp_path / f"chromium-profile-{len(list(tmp_path.glob('chromium-profile-*')))}"
    cmd = [str(CHROMIUM), *FLAGS, f"--user-data-dir={profile}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False,
                          env={**os.environ, "HOME": str(tmp_path)})


def entry_rows(dom: str) -> list[str]:
    """The ``data-model`` of each entry row of a leaderboard page's DOM, in page order."""
    return re.findall(r'<tr class="entry[^"]*" data-model="([^"]*)"', dom)
