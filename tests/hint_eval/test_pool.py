"""The runner's worker pool: errors of a job reach the caller as themselves, a dead worker is one EvalError,
and after a failure the jobs not yet started never start."""

from __future__ import annotations

import inspect
import os
import pickle
import time
from pathlib import Path

import pytest

from hint_eval import errors
from hint_eval.errors import EvalError, Problem, SubmissionError
from hint_eval.run.pool import run_jobs

PROBLEMS = [Problem(2, "p_neutral", "a number in [0, 1]", "-1", "clip it", "properties.p_neutral.minimum"),
            Problem(None, None, "a meta.json", "none", "write one", "required")]


def _instance(cls: type[BaseException]) -> BaseException:
    if issubclass(cls, SubmissionError):
        return cls("preds.csv", PROBLEMS, total=7, cap=1, counts={"required": 6, "properties.p_neutral.minimum": 1})
    return cls("model 'x' is wrong. Fix it.")


ERROR_CLASSES = [cls for _, cls in inspect.getmembers(errors, inspect.isclass)
                 if issubclass(cls, BaseException) and cls.__module__ == errors.__name__]


@pytest.mark.parametrize("cls", ERROR_CLASSES, ids=lambda cls: cls.__name__)
def test_every_error_survives_a_pickle_round_trip(cls):
    error = _instance(cls)
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is cls and str(back) == str(error)
    if isinstance(error, SubmissionError):
        assert (back.source, back.problems, back.total, back.cap, back.counts) == (
            error.source, error.problems, error.total, error.cap, error.counts)


def job(name: str, folder: str) -> str:
    """A job for the workers (importable by them): fail, die, sleep or just leave a mark in ``folder``."""
    if name == "invalid":
        time.sleep(0.3)  # the other jobs are handed over by then
        raise _instance(SubmissionError)
    if name == "killed":
        os._exit(3)
    if name == "slow":
        time.sleep(1.5)
    Path(folder, name).write_text("ran")
    return name


@pytest.mark.slow
def test_a_submission_error_in_a_worker_reaches_the_caller_as_itself_and_later_jobs_never_start(tmp_path):
    jobs = [("invalid", ()), ("slow", ()), ("late", ()), ("after", ("slow",))]
    with pytest.raises(SubmissionError) as caught:
        run_jobs(job, jobs, lambda name, results: (name, str(tmp_path)), workers=2)
    assert str(caught.value) == str(_instance(SubmissionError))
    assert caught.value.problems == PROBLEMS
    assert (tmp_path / "slow").is_file()  # it was running: it finished
    assert not (tmp_path / "late").exists() and not (tmp_path / "after").exists()


@pytest.mark.slow
def test_a_worker_that_dies_is_one_eval_error_that_suggests_one_thread(tmp_path):
    with pytest.raises(EvalError, match=r"worker process stopped while running model\(s\) killed.*--threads 1"):
        run_jobs(job, [("killed", ()), ("done", ())], lambda name, results: (name, str(tmp_path)), workers=2)
