"""Errors from the file system and from typed files: one paragraph, non-zero exit, no partial result."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
from pathlib import Path

import click
import pandas as pd
import pytest
from click.testing import CliRunner

from hint_eval.cli import cli
from hint_eval.errors import SubmissionError
from hint_eval.submission.validation import validate
from schemas.kit.atomic import write_files_atomically
from schemas.kit.clikit import reports_errors, run_cli
from tests.hint_eval.submission_utils import PROBA, predictions, release_facts

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def good_csv(fake_release, tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("sub") / "pred.csv"
    predictions(release_facts(fake_release), "random").to_csv(path, index=False)
    return path


def test_score_into_a_folder_that_cannot_exist_is_one_paragraph(fake_release, good_csv):
    result = CliRunner().invoke(cli, ["score", str(good_csv), "--data", str(fake_release), "--bootstrap", "5",
                                      "--out", "/proc/no-such-dir/summary.csv"])
    assert result.exit_code == 1, result.output
    assert "cannot read or write /proc/no-such-dir" in result.output and "ENOENT" in result.output
    assert ("Traceback" not in result.output and result.exception is None) or isinstance(result.exception, SystemExit)


def test_every_cli_reports_os_errors_without_a_traceback():
    """hint-data, hint-eval and hint-gen (the shared kit, schemas/kit/clikit.py) turn OSError into one paragraph."""
    code = """
import errno, sys, click
from {module} import {group}
@{group}.command("boom")
def boom():
    raise OSError(errno.ENOSPC, "No space left on device", "/data/out.parquet")
sys.argv = ["x", "boom"]
from {module} import main
main()
"""
    for module, group in (("hint_data.cli", "cli"), ("hint_eval.cli", "cli"), ("generator.cli", "cli")):
        done = subprocess.run([sys.executable, "-c", code.format(module=module, group=group)], capture_output=True,
                              text=True, cwd=ROOT)
        assert done.returncode == 1, (module, done.stderr)
        assert "cannot read or write /data/out.parquet: No space left on device" in done.stderr, done.stderr
        assert "Traceback" not in done.stderr


def test_the_kit_explains_each_errno_and_leaves_other_errors_alone(monkeypatch):
    @click.command()
    @reports_errors(ValueError)
    def disk_full():
        raise OSError(errno.ENOSPC, "No space left on device", "/x/y.csv")

    result = CliRunner().invoke(disk_full, [])
    assert result.exit_code == 1 and "The disk is full" in result.output and "/x/y.csv" in result.output

    @click.group()
    def group():
        pass

    @group.command("bug")
    def bug():
        raise RuntimeError("a bug stays a bug")

    monkeypatch.setattr(sys, "argv", ["x", "bug"])
    with pytest.raises(RuntimeError):
        run_cli(group, (ValueError,))()


def test_result_files_are_written_as_a_set(tmp_path, monkeypatch):
    csv, js = tmp_path / "summary.csv", tmp_path / "summary.json"
    write_files_atomically({csv: "old csv", js: "old json"})
    real = os.replace

    def fail_on_json(src, dst):
        if str(dst).endswith(".json"):
            raise OSError(errno.ENOSPC, "No space left on device", str(dst))
        return real(src, dst)

    monkeypatch.setattr(os, "replace", fail_on_json)
    with pytest.raises(OSError):
        write_files_atomically({csv: "new csv", js: "new json"})
    monkeypatch.setattr(os, "replace", real)
    assert csv.read_text() == "old csv" and js.read_text() == "old json"  # the CSV got its old version back
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.csv", "summary.json"]  # no temporaries left
    new = tmp_path / "new"
    monkeypatch.setattr(os, "replace", fail_on_json)
    with pytest.raises(OSError):
        write_files_atomically({new / "s.csv": "a", new / "s.json": "b"})
    assert list(new.iterdir()) == []  # a new set that failed leaves nothing


def test_results_write_needs_both_files(fake_release, good_csv, tmp_path, monkeypatch):
    import hint_eval

    results = hint_eval.score(good_csv, data=fake_release, bootstrap=5)
    monkeypatch.setattr(type(results), "to_json", lambda self: {"bad": float("nan")})  # the JSON twin cannot be made
    with pytest.raises(ValueError):
        results.write(tmp_path / "out" / "summary.csv")
    assert not (tmp_path / "out" / "summary.csv").exists()


def test_validate_a_path_that_is_not_a_regular_file(fake_release, tmp_path):
    result = CliRunner().invoke(cli, ["validate", "/dev/null", "--data", str(fake_release)])
    assert result.exit_code == 1
    assert "not a regular file" in result.output and "no such file" not in result.output
    with pytest.raises(SubmissionError, match="a folder"):
        validate(tmp_path, data=fake_release)


def test_parquet_probabilities_stored_as_text_are_refused(fake_release, tmp_path):
    frame = predictions(release_facts(fake_release), "random")
    frame["p_collaborative"] = frame["p_collaborative"].map(lambda v: f"{v:.6f}")
    frame.to_parquet(tmp_path / "p.parquet", index=False)
    with pytest.raises(SubmissionError) as info:
        validate(tmp_path / "p.parquet", data=fake_release)
    [problem] = [p for p in info.value.problems if p.column == "p_collaborative"]
    assert "a column of numbers" in problem.expected and "string" in problem.found
    assert "astype(float)" in problem.fix and problem.rule == "properties.p_collaborative.type"
    # the same text in a CSV is just numbers (CSV has no types) and stays valid
    frame.to_csv(tmp_path / "p.csv", index=False)
    assert validate(tmp_path / "p.csv", data=fake_release).rows == len(frame)
    assert list(pd.read_csv(tmp_path / "p.csv").columns[-3:]) == PROBA
