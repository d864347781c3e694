"""The leaderboard page in a real browser: headless Chromium runs its script, shows one row per entry, sorts.

Chromium comes from the system's packages (tests/hint_eval/chromium.py): without it these tests
fail with the instruction to install it; they never skip quietly. Set
``HINT_SCREENSHOT_OUT=path.png`` to keep the screenshot (docs/images/leaderboard.png is made that
way).
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import pytest

from tests.hint_eval import chromium
from tests.hint_eval.chromium import entry_rows, run_chromium

PNG = b"\x89PNG\r\n\x1a\n"

pytestmark = pytest.mark.slow


@pytest.fixture
def page(fake_board, fake_site) -> tuple[Path, int]:
    """The page of the shared board of the fake entries (tests/hint_eval/conftest.py) and its number of entries."""
    return fake_site.out_dir / "index.html", len(fake_board.standings)


def test_page_runs_its_script_and_has_one_row_per_entry(page, tmp_path):
    index, n_entries = page
    result = run_chromium(tmp_path, "--dump-dom", index.as_uri())
    assert result.returncode == 0, result.stderr[-2000:]
    dom = result.stdout
    assert 'data-state="interactive"' in dom  # the inline script ran to its end
    assert len(entry_rows(dom)) == n_entries == 4
    assert f'data-count="{n_entries}"' in dom
    assert entry_rows(dom) == ["oracle", "noisy", "noisy-twin", "random"]  # ranked order


def test_page_sorts_by_a_column(page, tmp_path):
    index, _ = page
    by_name = run_chromium(tmp_path, "--dump-dom", index.as_uri() + "#sort=model")
    assert entry_rows(by_name.stdout) == ["noisy", "noisy-twin", "oracle", "random"]
    assert 'data-sorted-by="model"' in by_name.stdout
    worst_first = run_chromium(tmp_path, "--dump-dom", index.as_uri() + "#sort=accuracy:asc")
    assert entry_rows(worst_first.stdout)[0] == "random"
    mtcp = run_chromium(tmp_path, "--dump-dom", index.as_uri() + "#sort=mtcp_3m")  # lower is better: best first
    assert entry_rows(mtcp.stdout)[0] == "oracle" and entry_rows(mtcp.stdout)[-1] == "random"


def test_page_screenshot(page, tmp_path):
    index, _ = page
    shot = tmp_path / "leaderboard.png"
    result = run_chromium(tmp_path, "--window-size=1400,900", f"--screenshot={shot}", index.as_uri())
    assert result.returncode == 0, result.stderr[-2000:]
    data = shot.read_bytes()
    assert data.startswith(PNG) and len(data) > 20_000  # a rendered page, not a blank one
    keep = os.environ.get("HINT_SCREENSHOT_OUT")
    if keep:
        shutil.copyfile(shot, keep)


def test_page_says_what_it_ranks_by_and_its_table_fits_a_1400_px_window(page, tmp_path):
    index, _ = page
    result = run_chromium(tmp_path, "--window-size=1400,900", "--dump-dom", index.as_uri())
    assert result.returncode == 0, result.stderr[-2000:]
    dom = result.stdout
    intro = " ".join(re.findall(r'<p class="lede">(.*?)</p>', dom, flags=re.S))
    assert "Ranked by the early-recognition score" in intro
    assert "Ranks are by" not in intro  # one statement of the ranking, not two that disagree
    width = int(re.search(r'data-width="(\d+)"', dom).group(1))
    room = int(re.search(r'data-room="(\d+)"', dom).group(1))
    assert 1000 < room <= 1400 and width <= room, f"the table needs {width} px and has {room}: it scrolls sideways"


def test_missing_chromium_fails_with_the_setup_instruction(tmp_path, monkeypatch):
    monkeypatch.setattr(chromium, "CHROMIUM", tmp_path / "no-chromium")
    with pytest.raises(pytest.fail.Exception, match=r"tests/system_setup\.sh"):
        run_chromium(tmp_path, "--version")
