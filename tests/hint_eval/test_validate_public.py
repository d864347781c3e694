"""Public-only validation (docs/design.md section 12, issue 20): what the board answers reveals nothing hidden.

The attack of issue 20: submit something small and read the problems back. Against the full
release the problems name every trigger frame (and so, by the missing spatial 1 m triggers, the
adversarial episodes); the public-only validation must say nothing that the public export does
not, so two releases with the same public export and different hidden labels and triggers give
exactly the same answer.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from hint_data.public import export_public
from hint_eval.cli import cli
from hint_eval.errors import SubmissionError
from hint_eval.submission.testset import load_testset
from hint_eval.submission.validation import validate, validate_public
from tests.hint_eval.submission_utils import PROBA, predictions, relabel_hidden

ATTACKS = ("one row", "missing episodes", "missing frames", "frames 100 to 130 only", "two noise levels, one partial",
           "broken rows and missing ones", "no episode_id column", "no rows")
HIDDEN_WORDS = ("trigger", "spatial", "temporal", "snapshot", "label", "private", "half", "truth")


@pytest.fixture(scope="module")
def releases(fake_release, tmp_path_factory):
    """The fake release and a copy with the same public part and other hidden labels and triggers."""
    return fake_release, relabel_hidden(fake_release, tmp_path_factory.mktemp("relabelled") / "hint-fake")


@pytest.fixture(scope="module")
def public_export(fake_release, tmp_path_factory):
    return export_public(fake_release, tmp_path_factory.mktemp("public") / "hint-fake")


def _digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_the_two_releases_differ_only_in_what_is_hidden(releases):
    a, b = releases
    for public in ["manifest.json", "DATACARD.md", *(str(p.relative_to(a)) for p in a.glob("test/noise-*/*.parquet"))]:
        assert _digest(a / public) == _digest(b / public), public
    full_a, full_b = load_testset(a), load_testset(b)
    assert (full_a.labels != full_b.labels).all()
    assert not full_a.triggers[["episode_id", "frame"]].equals(full_b.triggers[["episode_id", "frame"]])


def _every_frame(testset, noise=(0.0,)) -> pd.DataFrame:
    return predictions(dataclasses.replace(testset, labels=np.zeros(testset.n_episodes, np.int8)), "random",
                       noise=noise)


def _attacks(testset) -> dict[str, pd.DataFrame]:
    """Submissions an attacker would send to read the hidden set from the problems (keys: :data:`ATTACKS`)."""
    full = _every_frame(testset)
    first = testset.episodes[0]
    one_row = pd.DataFrame({"episode_id": [first], "frame": [0], "noise": [0.0], "p_adversarial": [0.2],
                            "p_collaborative": [0.3], "p_neutral": [0.5]})
    mixed = full.iloc[::3].copy()
    mixed.loc[mixed.index[0], "episode_id"] = "no-such-episode"
    mixed.loc[mixed.index[1], "frame"] = int(testset.frames[0]) + 3
    mixed.loc[mixed.index[2], "p_neutral"] = 0.9
    mixed = pd.concat([mixed, mixed.iloc[[5]]])
    return {
        "one row": one_row,
        "missing episodes": full[~full["episode_id"].isin(testset.episodes[:3])],
        "missing frames": full[full["frame"] % 2 == 0],
        "frames 100 to 130 only": full[full["frame"].between(100, 130)],
        "two noise levels, one partial": pd.concat([full, _every_frame(testset, (0.05,)).iloc[::7]]),
        "broken rows and missing ones": mixed,
        "no episode_id column": full.drop(columns="episode_id").assign(extra=1),
        "no rows": full.iloc[:0],
    }


def _answer(run) -> dict:
    """Everything a team reads back from one validation: message, total, counts and every field of every item."""
    with pytest.raises(SubmissionError) as info:
        run()
    exc = info.value
    return {"message": str(exc), "total": exc.total, "counts": exc.counts,
            "items": [dataclasses.asdict(p) for p in exc.problems]}


def _words(answer: dict) -> str:
    return json.dumps(answer).lower()


@pytest.mark.parametrize("attack", ATTACKS)
def test_public_validation_answers_the_same_whatever_is_hidden(releases, public_export, tmp_path, attack):
    a, b = releases
    full_a, full_b = load_testset(a), load_testset(b)
    folder = tmp_path / "srv" / "uploads" / "team-7"
    folder.mkdir(parents=True)
    path = folder / "predictions.csv"
    _attacks(full_a)[attack].to_csv(path, index=False)
    answers = {
        "board, release A": _answer(lambda: validate_public(path, data=full_a, name="mine.csv")),
        "board, release B": _answer(lambda: validate_public(path, data=full_b, name="mine.csv")),
        "folder A": _answer(lambda: validate(path, data=a, public=True, name="mine.csv")),
        "public export": _answer(lambda: validate_public(path, data=public_export, name="mine.csv")),
    }
    reference = answers["board, release A"]
    for where, answer in answers.items():
        assert answer == reference, f"{attack}: {where} differs from release A"
    text = _words(reference)
    assert not [w for w in HIDDEN_WORDS if w in text], (attack, text[:2000])
    for snapshot in [*full_a.triggers["snapshot_id"], *full_b.triggers["snapshot_id"]]:
        assert snapshot.lower() not in text
    assert str(tmp_path).lower() not in text and "srv" not in text
    assert reference["message"].startswith("mine.csv is not a valid")
    assert set(reference["counts"]) <= {"public.coverage", "x-hint.episode_membership", "x-hint.frame_range",
                                        "x-hint.key", "x-hint.probability_sum", "required", "additionalProperties",
                                        "x-hint.coverage"}


def test_the_trigger_aware_validation_is_what_leaked(releases, tmp_path):
    """The offline validation against a full release names triggers: it differs between A and B, so the test above
    would catch a public mode that leaned on it."""
    a, b = releases
    path = tmp_path / "one.csv"
    _attacks(load_testset(a))["one row"].to_csv(path, index=False)
    answer_a = _answer(lambda: validate(path, data=a))
    answer_b = _answer(lambda: validate(path, data=b))
    assert answer_a != answer_b
    assert "trigger frame" in answer_a["message"] and "spatial 1 trigger" in answer_a["message"]
    assert "spatial 1 trigger" not in answer_b["message"]  # the relabelled copy has no 1 m cell


def test_public_coverage_counts_every_frame_and_names_the_first_missing(releases):
    full = load_testset(releases[0])
    sub = _every_frame(full).drop(index=[5, 6, 7])
    answer = _answer(lambda: validate_public(sub, data=full))
    assert answer["counts"] == {"public.coverage": 3} and answer["total"] == 3
    first = answer["items"][0]
    assert first["rule"] == "public.coverage" and first["line"] is None
    assert f"episode {full.episodes[0]!r}, frame 5, noise 0" in first["expected"]
    assert f"{full.complete_rows:,} rows per noise level" in first["fix"]
    one_row = _answer(lambda: validate_public(sub.iloc[:1], data=full))
    assert one_row["total"] == full.complete_rows - 1  # every frame counts, not the hidden triggers


def test_trigger_frames_only_is_valid_offline_but_not_in_public(releases):
    full = load_testset(releases[0])
    sub = predictions(full, "oracle", noise=(0.0,), frames="triggers")
    assert validate(sub, data=full).rows == len(sub)
    answer = _answer(lambda: validate_public(sub, data=full))
    assert answer["counts"] == {"public.coverage": full.complete_rows - len(sub)}


def test_a_valid_public_submission_can_be_scored_with_the_hosts_release(releases):
    from hint_eval.scoring.score import score_report

    full = load_testset(releases[0])
    sub = predictions(full, "oracle")
    report = validate_public(sub, data=full)
    assert report.complete and report.testset is full  # the host's full test set, for scoring
    assert all(share == 1.0 for share in report.mtcp_coverage.values())
    results = score_report(report, bootstrap=0)
    reference = results.summary.query("trigger_type == 'reference' and metric == 'accuracy' and noise == 0.0")
    assert reference["value"].iloc[0] == 1.0


def test_meta_problems_name_no_server_path(releases, tmp_path):
    full = load_testset(releases[0])
    folder = tmp_path / "srv" / "uploads"
    folder.mkdir(parents=True)
    _every_frame(full).to_csv(folder / "predictions.csv", index=False)
    (folder / "meta.json").write_text("{not json")
    answer = _answer(lambda: validate_public(folder / "predictions.csv", data=full))
    assert "meta.json" in answer["message"] and "not JSON" in answer["message"]
    missing = _answer(lambda: validate_public(folder / "predictions.csv", data=full, meta=folder / "gone.json"))
    for text in (_words(answer), _words(missing)):
        assert "srv" not in text and str(tmp_path).lower() not in text
    assert answer["message"].startswith("predictions.csv is not a valid")  # the file's own name by default


def test_unreadable_uploads_name_no_server_path(releases, tmp_path):
    full = load_testset(releases[0])
    folder = tmp_path / "srv" / "uploads"
    folder.mkdir(parents=True)
    for name, content in [("p.parquet", b"not parquet"), ("p.csv.gz", b"not gzip"), ("p.csv", b"")]:
        (folder / name).write_bytes(content)
        answer = _answer(lambda n=name: validate_public(folder / n, data=full, name="upload"))
        assert "a readable" in answer["message"] and "srv" not in _words(answer), answer["message"]


def test_the_cli_validates_in_public(releases, tmp_path):
    a, b = releases
    path = tmp_path / "one.csv"
    _attacks(load_testset(a))["one row"].to_csv(path, index=False)
    outputs = []
    for release in (a, b):
        result = CliRunner().invoke(cli, ["validate", str(path), "--data", str(release), "--public"])
        assert result.exit_code == 1, result.output
        outputs.append(result.output)
    assert outputs[0] == outputs[1] and "trigger" not in outputs[0] and "public.coverage" in outputs[0]
    complete = tmp_path / "complete.csv"
    _every_frame(load_testset(a), (0.0, 0.05, 0.1)).to_csv(complete, index=False)
    result = CliRunner().invoke(cli, ["validate", str(complete), "--data", str(a), "--public"])
    assert result.exit_code == 0 and "valid submission" in result.output, result.output
    assert set(pd.read_csv(complete).columns[-3:]) == set(PROBA)
