"""Fixtures the hint_eval tests share: synthetic leaderboard entries on the fake release, their board and site.

Session-scoped, so the leaderboard, page, board and early-ranking tests build them once per test
process (``make test`` runs two); tests read them and write elsewhere.
"""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def fake_entries(fake_release, tmp_path_factory) -> Path:
    """Submissions for the fake release (oracle, noisy, noisy-twin, random, invalid, other-version; report_fixtures)."""
    from tests.hint_eval.report_fixtures import make_entries

    return make_entries(fake_release, tmp_path_factory.mktemp("entries"))


@pytest.fixture(scope="session")
def fake_board(fake_entries, fake_release):
    """The leaderboard of :func:`fake_entries` (300 paired resamples, seed 0)."""
    from hint_eval.leaderboard.ranking import build_leaderboard

    return build_leaderboard(fake_entries, data=fake_release, bootstrap=300, seed=0)


@pytest.fixture(scope="session")
def fake_site(fake_board, tmp_path_factory):
    """:func:`fake_board` written out: leaderboard.md/.csv, index.html, summary.csv and the report."""
    from hint_eval.leaderboard.output import write_leaderboard

    return write_leaderboard(fake_board, tmp_path_factory.mktemp("site"))
