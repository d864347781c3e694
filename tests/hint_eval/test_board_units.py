"""Board pieces that need no server: the public/private split, restricting a report to one half, and issue 20's
limits, checks and redaction."""

from __future__ import annotations

import numpy as np
import pytest

from hint_eval.board.jobs import restrict
from hint_eval.board.split import public_mask
from tests.hint_eval.report_fixtures import entry_predictions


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


def test_restrict_keeps_one_half(fake_release):
    from hint_eval.submission.testset import load_testset
    from hint_eval.submission.validation import validate_public

    full = entry_predictions(fake_release, 0.8, 0)
    report = validate_public(full, data=load_testset(fake_release))  # the host's full test set, as a job has it
    keep = public_mask(report.testset.episodes, report.testset.labels, "s")
    half = restrict(report, keep, "public")
    assert half.testset.n_episodes == keep.sum() and half.rows == len(full) * keep.sum() // keep.size
    assert set(half.testset.triggers["episode_id"]) == set(report.testset.episodes[keep])
    assert half.columns.code.max() == keep.sum() - 1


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

# ---- issue 20: the pieces that hold the board up, without a server --------------------------------------------------
def test_boundaries_rfc_2046_allows_and_json_depth_is_linear():
    from hint_eval.board.upload import UploadRejected, boundary_of, json_depth

    assert boundary_of("multipart/form-data; boundary=abc-123") == b"abc-123"
    assert boundary_of('multipart/form-data; boundary="a b:c"') == b"a b:c"
    for bad in ("x" * 71, "x" * 257, "ends-in-space ", "semi\x00colon"):
        with pytest.raises(UploadRejected) as err:
            boundary_of(f'multipart/form-data; boundary="{bad}"')
        assert err.value.status == 400 and "RFC 2046" in err.value.message
    with pytest.raises(UploadRejected) as err:
        boundary_of("application/json")
    assert err.value.status == 415
    assert json_depth(b'{"model": "x", "latency": [{"device": "cpu"}]}') == 3
    assert json_depth(b'{"text": "[[[[{{{{"}') == 1  # brackets inside strings do not nest
    assert json_depth(b"[" * 200_000 + b"]" * 200_000) == 200_000


def test_host_problem_lets_loopback_through_and_names_the_fix_otherwise():
    from hint_eval.board.server import host_problem

    assert host_problem("127.0.0.1", False) is None and host_problem("::1", False) is None
    assert host_problem("localhost", False) is None
    problem = host_problem("0.0.0.0", False)
    assert problem is not None and "--public" in problem and "TLS" in problem
    assert host_problem("0.0.0.0", True) is None


def test_redact_names_the_uploaded_file_only():
    from hint_eval.board.redact import redact, submission_paths

    paths = submission_paths("/srv/st/submissions/ab12/predictions.parquet", "/srv/st/submissions/ab12/meta.json",
                             "/srv/hint/hint-2.0")
    problems = {"message": "/srv/st/submissions/ab12/predictions.parquet is not valid",
                "items": [{"found": "no file at /srv/st/submissions/ab12/meta.json", "fix": "see /srv/hint/hint-2.0",
                           "line": 3}]}
    shown = redact(problems, paths)
    assert shown == {"message": "predictions.parquet is not valid",
                     "items": [{"found": "no file at meta.json", "fix": "see the scoring bundle", "line": 3}]}


def test_a_job_ends_done_error_crashed_or_over_a_limit():
    import os
    import signal
    import threading

    from hint_eval.board.isolation import Isolator, JobLimits

    isolator = Isolator(["hint_eval.board.forkserver_init"])
    limits = JobLimits(memory_mb=200, timeout_s=2)
    done = isolator.run("operator:add", (2, 3), limits)
    assert done.kind == "done" and done.value == 5 and done.pid != os.getpid()
    error = isolator.run("math:sqrt", (-1,), limits)
    assert error.kind == "error" and isinstance(error.value, ValueError) and "Traceback" in error.detail
    assert isolator.run("time:sleep", (30,), limits).kind == "timeout"
    watched = isolator.run("operator:mul", (b"x", 300 << 20), limits)  # 300 MB touched: over 200, stopped by the watch
    assert watched.kind == "memory" and watched.peak_mb > 200 and not watched.detail
    burst = isolator.run("operator:mul", (b"x", 1 << 30), limits)  # past the address-space backstop: MemoryError
    assert burst.kind == "memory" and "backstop" in burst.detail
    killed = isolator.run("time:sleep", (30,), limits,
                          on_start=lambda pid: threading.Timer(0.3, os.kill, (pid, signal.SIGKILL)).start())
    assert killed.kind == "crashed" and "SIGKILL" in killed.detail
    stop = threading.Event()
    threading.Timer(0.3, stop.set).start()
    assert isolator.run("time:sleep", (30,), limits, cancel=stop).kind == "cancelled"


def test_a_database_of_an_older_board_gets_the_new_columns(tmp_path):
    import sqlite3

    from hint_eval.board.db import make_engine

    db = tmp_path / "old.sqlite3"
    make_engine(str(db)).dispose()
    with sqlite3.connect(db) as conn:  # as the board before final marks made it
        conn.execute("ALTER TABLE submissions DROP COLUMN final_at")
    make_engine(str(db)).dispose()
    with sqlite3.connect(db) as conn:
        columns = {row[1] for row in conn.execute("PRAGMA table_info(submissions)")}
    assert "final_at" in columns


def test_submit_prints_every_score_a_board_ranks_with():
    from hint_eval.board.client import SHOWN
    from hint_eval.leaderboard.ranking import ranking_for

    for version in ("1.0", "2.0", "3.0"):
        missing = {m.key for m in ranking_for(version).metrics} - {"latency_cpu_ms"} - set(SHOWN)
        assert not missing, f"hint-eval submit --wait would not print {missing} of the {version} board"
