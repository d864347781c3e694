"""Board pieces that need no server: the public/private split and the board's coverage rule."""

from __future__ import annotations

import numpy as np
import pytest

from hint_eval.board.jobs import COVERAGE_RULE, check_complete, restrict
from hint_eval.board.split import public_mask
from hint_eval.errors import SubmissionError
from tests.hint_eval.report_fixtures import _predictions


def test_halves_are_balanced_per_class_stable_and_depend_on_the_secret():
    ids = np.array([f"{i:012x}" for i in range(300)], dtype=object)
    labels = np.repeat([0, 1, 2], 100)
    mask = public_mask(ids, labels, "secret-a")
    assert [int(mask[labels == c].sum()) for c in range(3)] == [50, 50, 50]
    assert np.array_equal(mask, public_mask(ids, labels, "secret-a"))
    other = public_mask(ids, labels, "secret-b")
    assert 0.3 < np.mean(mask == other) < 0.7  # another secret, another split
    odd = public_mask(ids[:7], np.zeros(7, int), "s")
    assert odd.sum() == 4


def test_check_complete_names_missing_frames_and_restrict_keeps_one_half(fake_release):
    from hint_eval.submission.validation import validate

    full = _predictions(fake_release, 0.8, 0)
    report = validate(full, data=fake_release)
    check_complete(report)  # every frame present: no error
    keep = public_mask(report.testset.episodes, report.testset.labels, "s")
    half = restrict(report, keep, "public")
    assert half.testset.n_episodes == keep.sum() and half.rows == len(full) * keep.sum() // keep.size
    assert set(half.testset.triggers["episode_id"]) == set(report.testset.episodes[keep])
    assert half.columns.code.max() == keep.sum() - 1

    trigger_frames = set(zip(report.testset.triggers["episode_id"], report.testset.triggers["frame"], strict=True))
    free = [i for i, (e, f) in enumerate(zip(full["episode_id"], full["frame"], strict=True))
            if (e, f) not in trigger_frames][:3]  # frames the validator itself does not require
    gappy = validate(full.drop(index=free), data=fake_release)
    with pytest.raises(SubmissionError) as err:
        check_complete(gappy)
    assert err.value.total == 3 and err.value.counts == {COVERAGE_RULE: 3}
    first = full.iloc[free[0]]
    assert f"episode {first['episode_id']!r}, frame {first['frame']}, noise 0" in str(err.value.problems[0])


def test_a_bad_team_name_or_server_url_gets_the_house_message():
    from hint_eval.board.auth import add_team
    from hint_eval.board.client import _Server
    from hint_eval.board.errors import BoardError

    with pytest.raises(BoardError, match=r"^The 'name' parameter of add_team must be a team name of 1-64 characters.* "
                                         r"Got '-lab' instead\. For example 'vision-lab'\.$"):
        add_team(None, "-lab")  # refused before the database is touched
    with pytest.raises(BoardError, match=r"^The 'server_url' parameter of submit must be a board URL.* Got 'ftp://b' "
                                         r"instead\. Pass \(with --server\)"):
        _Server("ftp://b", "token", timeout=1.0)
