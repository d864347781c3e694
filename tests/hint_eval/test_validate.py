"""Validation: the schema drives the checks, and every broken rule names its column, line and fix."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from jsonschema import Draft202012Validator

import schemas
from hint_eval.errors import SubmissionError
from hint_eval.submission.reading import meta_schema, row_schema
from hint_eval.submission.testset import suffix_complete
from hint_eval.submission.validation import check_rows, validate
from tests.hint_eval.submission_utils import predictions, release_facts


@pytest.fixture(scope="module")
def good(fake_release):
    return predictions(release_facts(fake_release), "random")


def _problems(exc: SubmissionError) -> str:
    return "\n".join(str(p) for p in exc.problems)


@pytest.mark.parametrize("name", ["submission.schema.json", "submission-meta.schema.json"])
def test_schema_documents_are_valid_and_their_examples_validate(name):
    document = schemas.load(name)
    Draft202012Validator.check_schema(document)
    assert document["$id"].endswith(name) and document["x-version"]
    validator = Draft202012Validator(document)
    for example in document["examples"]:
        validator.validate(example)

    def walk(node):
        for key, prop in node.get("properties", {}).items():
            assert prop.get("description"), f"{name}: property {key!r} has no description"
            walk(prop)
        if isinstance(node.get("items"), dict):
            walk(node["items"])

    walk(document)


def test_row_schema_agrees_with_the_release_layout():
    schema = row_schema()
    layout = schemas.layout()
    assert schema["properties"]["noise"]["enum"] == layout["noise_levels"]
    assert schema["x-hint"]["class_order"] == layout["labels"]
    assert schema["x-hint"]["probability_sum"]["columns"] == [f"p_{c}" for c in layout["labels"]]


def test_a_complete_submission_is_valid(fake_release, good, tmp_path):
    path = tmp_path / "pred.csv"
    good.to_csv(path, index=False)
    report = validate(path, data=fake_release)
    assert report.rows == len(good) and report.complete
    assert report.noise_levels == (0.0, 0.05, 0.1) and not report.missing_noise_levels
    assert all(share == 1.0 for share in report.mtcp_coverage.values())
    assert "valid submission" in report.summary()


def _break(df: pd.DataFrame, column: str, value, row: int = 3) -> pd.DataFrame:
    out = df.copy()
    out[column] = out[column].astype(object)
    out.loc[row, column] = value
    return out


def _bad_values():
    """One value that breaks each declared keyword of each column (read from the schema)."""
    for name, rule in row_schema()["properties"].items():
        for keyword in rule:
            if keyword in ("description", "x-fix"):
                continue
            if keyword == "type":
                yield name, keyword, "" if rule["type"] == "string" else "abc"
            elif keyword == "minimum":
                yield name, keyword, rule["minimum"] - 1
            elif keyword == "maximum":
                yield name, keyword, rule["maximum"] + 0.5
            elif keyword == "enum":
                yield name, keyword, max(rule["enum"]) + 1
            elif keyword == "minLength":
                yield name, keyword, ""
            else:
                raise AssertionError(f"no test value for keyword {keyword!r} of {name!r}: add one here")


@pytest.mark.parametrize(("column", "keyword", "value"), list(_bad_values()))
def test_each_declared_column_rule_is_checked_and_named(fake_release, good, tmp_path, column, keyword, value):
    bad = _break(good, column, value)
    if keyword == "minLength":  # a CSV cannot hold an empty string (it reads as an empty cell): use Parquet
        path = tmp_path / "pred.parquet"
        bad[column] = bad[column].astype(str)
        bad.to_parquet(path, index=False)
    else:
        path = tmp_path / "pred.csv"
        bad.to_csv(path, index=False)
    with pytest.raises(SubmissionError) as info:
        validate(path, data=fake_release)
    hits = [p for p in info.value.problems if p.column == column]
    assert hits, _problems(info.value)
    assert hits[0].line == 5  # data row 3 is line 5 (header = line 1)
    assert f"line 5, column {column}" in str(info.value)
    assert hits[0].rule == f"properties.{column}.{keyword}"
    assert hits[0].fix


def _broken_tables(good: pd.DataFrame, testset):
    first = testset.triggers.iloc[0]
    trigger_row = good.index[(good["episode_id"] == first["episode_id"]) & (good["frame"] == first["frame"])
                             & (good["noise"] == 0.0)][0]
    yield "x-hint.key", "episode_id,frame,noise", pd.concat([good.iloc[:4], good.iloc[[2]], good.iloc[4:]]), 6
    yield "x-hint.probability_sum", "p_adversarial+p_collaborative+p_neutral", _break(good, "p_neutral", 0.9), 5
    yield "x-hint.episode_membership", "episode_id", _break(good, "episode_id", "no-such-episode"), 5
    yield "x-hint.frame_range", "frame", _break(good, "frame", int(testset.frames[0]) + 5), 5
    yield "x-hint.coverage", None, good.drop(index=trigger_row), None
    yield "additionalProperties", "extra", good.assign(extra=1.0), 1
    yield "required", "p_neutral", good.drop(columns="p_neutral"), 1


def test_each_table_rule_is_checked_and_named(fake_release, good, tmp_path):
    testset = release_facts(fake_release)
    seen = set()
    for rule, column, bad, line in _broken_tables(good, testset):
        path = tmp_path / "pred.csv"
        bad.to_csv(path, index=False)
        with pytest.raises(SubmissionError) as info:
            validate(path, data=fake_release)
        hits = [p for p in info.value.problems if p.rule == rule]
        assert hits, f"{rule}: {_problems(info.value)}"
        assert hits[0].column == column and hits[0].line == line, str(hits[0])
        assert hits[0].expected and hits[0].found and hits[0].fix
        if column is not None:
            assert f"column {column}" in str(info.value)
        seen.add(rule.split(".")[-1])
    declared = {k for k, v in row_schema()["x-hint"].items() if isinstance(v, dict) and "fix" in v}
    assert declared - {"mtcp_coverage"} <= seen  # mtcp_coverage is not an error: tested in test_score


@pytest.mark.parametrize(("value", "found"), [("nan", "nan"), ("inf", "inf"), ("-inf", "-inf")])
def test_non_finite_probabilities_are_named(fake_release, good, tmp_path, value, found):
    path = tmp_path / "pred.csv"
    _break(good, "p_collaborative", value, row=10).to_csv(path, index=False)
    with pytest.raises(SubmissionError) as info:
        validate(path, data=fake_release)
    assert f"line 12, column p_collaborative: expected a finite number in [0, 1], found {found}" in str(info.value)


def test_reported_bad_rows_are_rejected_by_jsonschema_too(fake_release, good, tmp_path):
    bad = _break(_break(_break(good, "p_neutral", 1.5, row=1), "frame", -2, row=2), "noise", 0.3, row=4)
    path = tmp_path / "pred.csv"
    bad.to_csv(path, index=False)
    with pytest.raises(SubmissionError) as info:
        validate(path, data=fake_release)
    validator = Draft202012Validator(row_schema())
    column_rules = [p for p in info.value.problems if p.rule.startswith("properties.")]
    assert {p.line for p in column_rules} == {3, 4, 6}
    for problem in column_rules:
        row = bad.iloc[problem.line - 2].to_dict()
        row["frame"] = int(row["frame"])
        assert list(validator.iter_errors(row)), f"jsonschema accepts the row of {problem}"


def test_problems_are_capped_with_a_count_of_the_rest(fake_release, good, tmp_path):
    bad = good.copy()
    bad["p_neutral"] = 2.0
    path = tmp_path / "pred.csv"
    bad.to_csv(path, index=False)
    with pytest.raises(SubmissionError) as info:
        validate(path, data=fake_release, cap=10)
    assert len(info.value.problems) == 10
    assert info.value.total >= len(good)
    assert f"and {info.value.total - 10:,} more" in str(info.value)
    assert info.value.counts["properties.p_neutral.maximum"] == len(good)
    assert "Problems by rule: " in str(info.value)


def test_a_missing_noise_level_is_allowed_and_reported(fake_release, tmp_path):
    sub = predictions(release_facts(fake_release), "oracle", noise=(0.0, 0.1))
    report = validate(sub, data=fake_release)
    assert report.missing_noise_levels == (0.05,) and not report.complete
    assert "noise 0.05: not submitted" in report.summary()


def test_trigger_frames_only_is_valid_but_mtcp_is_not_covered(fake_release):
    sub = predictions(release_facts(fake_release), "oracle", frames="triggers")
    report = validate(sub, data=fake_release)
    assert all(share < 1.0 for share in report.mtcp_coverage.values())
    assert "MTCP missing" in report.summary()


def test_csv_gz_and_parquet_read_the_same(fake_release, good, tmp_path):
    good.to_csv(tmp_path / "p.csv.gz", index=False, compression="gzip")
    good.to_parquet(tmp_path / "p.parquet", index=False)
    a = validate(tmp_path / "p.csv.gz", data=fake_release)
    b = validate(tmp_path / "p.parquet", data=fake_release)
    assert a.rows == b.rows == len(good)
    np.testing.assert_allclose(a.columns.proba, b.columns.proba)


@pytest.mark.parametrize(("name", "content", "expected"), [
    ("pred.txt", b"x", "a file ending in .csv, .csv.gz or .parquet"),
    ("pred.parquet", b"not parquet", "a readable Parquet file"),
    ("pred.csv.gz", b"not gzip", "a readable CSV file"),
    ("pred.csv", b"", "a readable CSV file"),
])
def test_unreadable_files_get_a_message_not_a_traceback(fake_release, tmp_path, name, content, expected):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(SubmissionError) as info:
        validate(path, data=fake_release)
    assert expected in str(info.value) and str(path) in str(info.value)


def test_meta_that_breaks_its_schema_or_names_another_version(fake_release, good, tmp_path):
    good.to_csv(tmp_path / "pred.csv", index=False)
    (tmp_path / "meta.json").write_text(json.dumps({"model": "m", "modality": "radar", "dataset_version": "1.0"}))
    with pytest.raises(SubmissionError) as info:
        validate(tmp_path / "pred.csv", data=fake_release)
    text = str(info.value)
    assert "meta.json modality" in text and "'radar'" in text
    assert "meta.json dataset_version" in text and "'1.0'" in text and "--data 1.0" in text
    meta = {"model": "m", "modality": "lidar", "dataset_version": "fake"}
    report = validate(tmp_path / "pred.csv", data=fake_release, meta=meta)
    assert report.meta == meta
    Draft202012Validator(meta_schema()).validate(meta)


def test_check_rows_needs_no_release(good):
    assert check_rows(good) == len(good)
    with pytest.raises(SubmissionError, match="column p_neutral"):
        check_rows(_break(good, "p_neutral", -0.5))
    with pytest.raises(SubmissionError, match=r"repeat of line"):
        check_rows(pd.concat([good, good.iloc[[0]]], ignore_index=True))


def test_integral_float_frames_are_accepted_and_fractional_ones_named(fake_release, good, tmp_path):
    df = good.copy()
    df["frame"] = df["frame"].astype(float)
    path = tmp_path / "pred.csv"
    df.to_csv(path, index=False)
    assert validate(path, data=fake_release).rows == len(df)
    with pytest.raises(SubmissionError, match=r"line 5, column frame: expected a whole number >= 0, found 2.5"):
        _break(df, "frame", 2.5).to_csv(path, index=False)
        validate(path, data=fake_release)


def test_docs_column_table_matches_the_schema():
    from pathlib import Path

    from hint_eval.submission.describe import columns_markdown

    text = (Path(__file__).resolve().parents[2] / "docs" / "evaluation.md").read_text(encoding="utf-8")
    block = text.split("<!-- columns: generated from schemas/submission.schema.json -->\n")[1].split("\n<!-- end")[0]
    assert block.strip() == columns_markdown().strip(), "regenerate the table in docs/evaluation.md"


def test_check_rows_names_only_the_bad_cell(good):
    bad = _break(good, "frame", "abc", row=7)
    with pytest.raises(SubmissionError) as info:
        check_rows(bad)
    assert info.value.total == 1 and info.value.problems[0].line == 9


def test_an_empty_column_is_one_problem(fake_release, good, tmp_path):
    bad = good.copy()
    bad["p_collaborative"] = np.nan
    path = tmp_path / "pred.csv"
    bad.to_csv(path, index=False, na_rep="")
    with pytest.raises(SubmissionError) as info:
        validate(path, data=fake_release)
    empty = [p for p in info.value.problems if p.column == "p_collaborative"]
    assert len(empty) == 1 and "an empty column" in empty[0].found


def test_meta_with_nan_is_a_problem_not_a_crash(fake_release, good, tmp_path):
    good.to_csv(tmp_path / "pred.csv", index=False)
    (tmp_path / "meta.json").write_text('{"model": "m", "modality": "lidar", "dataset_version": "fake", '
                                        '"latency": [{"device": "cpu", "mean_ms": NaN}]}')
    with pytest.raises(SubmissionError, match="NaN is not a JSON number"):
        validate(tmp_path / "pred.csv", data=fake_release)
    with pytest.raises(SubmissionError, match="a value JSON cannot hold"):
        validate(good, data=fake_release, meta={"model": "m", "modality": "lidar", "dataset_version": "fake",
                                                "latency": [{"device": "cpu", "mean_ms": float("inf")}]})


def test_suffix_complete_marks_unbroken_tails():
    code = np.array([0, 0, 0, 1, 1])
    frame = np.array([2, 3, 4, 0, 2])  # episode 0 has frames 2-4 of 5; episode 1 misses frame 1 of 3
    full = suffix_complete(code, frame, np.array([5, 3]))
    assert full[0, 2] and not full[0, 1] and not full[0, 0]
    assert full[1, 2] and not full[1, 1] and not full[1, 0]


def test_a_gzip_of_several_members_reads_whole_and_a_truncated_one_is_refused(fake_release, good, tmp_path):
    import gzip

    text = good.to_csv(index=False).encode()
    half = text.index(b"\n", len(text) // 2) + 1
    (tmp_path / "two.csv.gz").write_bytes(gzip.compress(text[:half]) + gzip.compress(text[half:]))
    assert validate(tmp_path / "two.csv.gz", data=fake_release).rows == len(good)
    whole = gzip.compress(text)
    (tmp_path / "cut.csv.gz").write_bytes(whole[: len(whole) // 2])
    with pytest.raises(SubmissionError, match="a readable CSV file") as info:  # never half a table
        validate(tmp_path / "cut.csv.gz", data=fake_release)
    assert info.value.total == 1
