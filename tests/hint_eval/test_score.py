"""Scoring: hand-computed predictors end to end, scikit-learn agreement, missing MTCP, outputs and the CLI."""

from __future__ import annotations

import hashlib
import json
import re
import shutil

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner
from sklearn.metrics import accuracy_score, confusion_matrix, f1_score

import hint_eval
from hint_eval.cli import cli
from hint_eval.errors import ScoringError, SubmissionError
from hint_eval.scoring.results import STAMP_COLUMNS, SUMMARY_COLUMNS
from tests.hint_eval.submission_utils import predictions, release_facts

B = 200  # resamples in tests: enough to check intervals, fast on two cores


@pytest.fixture(scope="module")
def facts(fake_release):
    return release_facts(fake_release)


def _value(results, metric, ttype, tvalue=None, noise=0.0):
    return results.value(metric, ttype, tvalue, noise)


def test_always_correct_predictor(fake_release, facts):
    res = hint_eval.score(predictions(facts, "oracle"), data=fake_release, bootstrap=B)
    s = res.summary
    for metric in ("accuracy", "precision", "recall", "f1"):
        rows = s[s["metric"] == metric]
        assert np.allclose(rows["value"], 1.0) and np.allclose(rows["ci_low"], 1.0)
    mtcp = s[s["metric"] == "mtcp"]
    assert np.allclose(mtcp["value"], 0.0) and np.allclose(mtcp["ci_high"], 0.0)
    assert np.allclose(s.loc[s["metric"] == "never_correct_rate", "value"], 0.0)
    assert np.allclose(s.loc[s["metric"] == "accuracy_drop", "value"], 0.0)


def test_always_wrong_predictor_is_censored_at_the_episode_end(fake_release, facts):
    res = hint_eval.score(predictions(facts, "wrong"), data=fake_release, bootstrap=B)
    trig = facts.triggers
    cell = trig[(trig["trigger_type"] == "temporal") & (trig["trigger_value"] == 3)]
    expected = ((facts.frames[cell["code"]] - cell["frame"]) / 10).mean()
    assert _value(res, "mtcp", "temporal", 3) == pytest.approx(expected)
    assert _value(res, "never_correct_rate", "temporal", 3) == 1.0
    assert np.isnan(_value(res, "mtcp_observed", "temporal", 3))
    assert _value(res, "accuracy", "reference", None) == 0.0


def test_late_correct_predictor_delay(fake_release, facts):
    res = hint_eval.score(predictions(facts, "late:70"), data=fake_release, bootstrap=B)
    assert _value(res, "mtcp", "temporal", 3) == pytest.approx(4.0)  # trigger frame 30, correct from frame 70
    assert _value(res, "mtcp", "temporal", 7) == pytest.approx(0.0)
    assert _value(res, "accuracy", "temporal", 3) == 0.0 and _value(res, "accuracy", "temporal", 9) == 1.0
    assert _value(res, "mtcp_observed", "temporal", 1) == pytest.approx(6.0)


def test_random_predictions_match_sklearn_per_cell(fake_release, facts):
    res = hint_eval.score(predictions(facts, "random", seed=3), data=fake_release, bootstrap=B)
    snaps = res.snapshot_predictions
    assert list(snaps.columns) == ["snapshot_id", "episode_id", "trigger_type", "trigger_value", "frame", "noise",
                                   "label", "pred", "p_adversarial", "p_collaborative", "p_neutral", "correct"]
    assert len(snaps) == len(facts.triggers) * 3
    for (ttype, tvalue, noise), cell in snaps.groupby(["trigger_type", "trigger_value", "noise"]):
        labels = sorted(cell["label"].unique())
        accuracy = accuracy_score(cell["label"], cell["pred"])
        assert _value(res, "accuracy", ttype, tvalue, noise) == pytest.approx(accuracy)
        f1 = f1_score(cell["label"], cell["pred"], labels=labels, average="macro", zero_division=0)
        assert _value(res, "f1", ttype, tvalue, noise) == pytest.approx(f1)
        np.testing.assert_array_equal(res.confusion(ttype, tvalue, noise),
                                      confusion_matrix(cell["label"], cell["pred"], labels=[0, 1, 2]))
    ref = snaps[(snaps["noise"] == 0.0) & (((snaps["trigger_type"] == "spatial") & (snaps["trigger_value"] == 3))
                                           | ((snaps["trigger_type"] == "temporal") & (snaps["trigger_value"] == 5)))]
    assert _value(res, "accuracy", "reference") == pytest.approx(ref["correct"].mean())
    assert res.confusion("reference").sum() == len(ref)
    s = res.summary
    acc = s[s["metric"] == "accuracy"]
    assert ((acc["ci_low"] <= acc["value"] + 1e-12) & (acc["value"] <= acc["ci_high"] + 1e-12)).all()
    drop = s[(s["metric"] == "accuracy_drop") & (s["noise"] == 0.1)]["value"].iloc[0]
    assert drop == pytest.approx(_value(res, "accuracy", "reference", None, 0.0)
                                 - _value(res, "accuracy", "reference", None, 0.1))


def test_summary_has_the_design_columns_and_conventions(fake_release, facts):
    meta = {"model": "m1", "modality": "lidar", "dataset_version": "fake",
            "latency": [{"device": "cpu", "mean_ms": 0.5, "p50_ms": 0.4, "p95_ms": 0.9, "measured_by": "self"}]}
    res = hint_eval.score(predictions(facts, "random"), data=fake_release, meta=meta, bootstrap=B)
    s = res.summary
    assert list(s.columns) == SUMMARY_COLUMNS
    assert set(s["model"]) == {"m1"}
    assert s.loc[s["trigger_type"] == "reference", "trigger_value"].isna().all()
    assert (s.loc[s["trigger_type"] != "all", "device"] == "").all()
    assert {"accuracy", "precision", "recall", "f1", "mtcp", "mtcp_observed", "never_correct_rate",
            "accuracy_drop", "latency_ms_mean", "latency_ms_p50", "latency_ms_p95"} <= set(s["metric"])
    latency = res.notes[res.notes["trigger_type"] == "all"]
    assert set(latency["source"]) == {"self-reported"} and set(latency["device"]) == {"cpu"}
    assert _value(res, "latency_ms_p95", "all", None, None) == 0.9
    assert set(s["trigger_type"]) == {"spatial", "temporal", "reference", "episode", "all"}


def test_trigger_frames_only_scores_accuracy_and_reports_mtcp_missing(fake_release, facts):
    res = hint_eval.score(predictions(facts, "oracle", frames="triggers"), data=fake_release, bootstrap=B)
    assert _value(res, "accuracy", "spatial", 3) == 1.0 and _value(res, "f1", "temporal", 5) == 1.0
    d = res.details
    mtcp = d[d["metric"].isin(["mtcp", "mtcp_observed", "never_correct_rate"])]
    assert mtcp["value"].isna().all() and mtcp["ci_low"].isna().all()
    assert mtcp["note"].str.startswith("missing").all() and not (mtcp["value"] == 0).any()
    assert "mtcp missing" in res.table()


def test_a_missing_noise_level_is_reported_and_not_scored(fake_release, facts):
    res = hint_eval.score(predictions(facts, "oracle", noise=(0.05, 0.1)), data=fake_release, bootstrap=B)
    assert res.missing == [{"what": "noise 0", "reason": "not submitted: no metrics at this noise level"}]
    s = res.details
    assert not (s["noise"] == 0.0).any()
    drops = s[s["metric"] == "accuracy_drop"]
    assert drops["value"].isna().all() and drops["note"].str.contains("not submitted").all()


def test_bootstrap_is_seeded(fake_release, facts):
    sub = predictions(facts, "random", seed=1)
    a = hint_eval.score(sub, data=fake_release, bootstrap=B, seed=7).summary
    b = hint_eval.score(sub, data=fake_release, bootstrap=B, seed=7).summary
    c = hint_eval.score(sub, data=fake_release, bootstrap=B, seed=8).summary
    pd.testing.assert_frame_equal(a, b)
    assert not np.allclose(a["ci_low"].fillna(0), c["ci_low"].fillna(0))
    none = hint_eval.score(sub, data=fake_release, bootstrap=0).summary
    assert none["ci_low"].isna().all()


def test_write_csv_and_json(fake_release, facts, tmp_path):
    res = hint_eval.score(predictions(facts, "random"), data=fake_release, bootstrap=B, model="x")
    out = res.write(tmp_path / "r" / "summary.csv")
    back = pd.read_csv(out, keep_default_na=False)
    assert list(back.columns) == SUMMARY_COLUMNS + STAMP_COLUMNS and len(back) == len(res.summary)
    ref = back[back["trigger_type"] == "reference"]
    assert (ref["trigger_value"] == "").all() and (back["device"] == "").all()
    spatial = back[back["trigger_type"] == "spatial"]
    assert set(spatial["trigger_value"]) == {"1", "2", "3", "4", "5", ""}  # "": the accuracy_auc and hard_accuracy rows
    assert set(spatial.loc[spatial["trigger_value"] == "", "metric"]) == {"accuracy_auc", "hard_accuracy"}
    assert set(back["dataset_version"]) == {"fake"} and set(back["bootstrap"]) == {B}
    assert set(back["manifest_sha256"]) == {hashlib.sha256((fake_release / "manifest.json").read_bytes()).hexdigest()}
    doc = json.loads(out.with_suffix(".json").read_text())
    for key in ("toolkit_version", "dataset_version", "manifest_sha256", "schema_version", "time", "bootstrap", "seed"):
        assert key in doc["stamp"]
    assert doc["stamp"]["dataset_version"] == "fake" and len(doc["results"]) == len(back)
    assert {"source", "note"} <= set(doc["results"][0])
    assert not list(out.parent.glob(".*tmp*"))


def test_public_release_validates_but_cannot_be_scored(fake_release, facts, tmp_path):
    public = tmp_path / "hint-public"
    shutil.copytree(fake_release, public)
    (public / "test/labels.parquet").unlink()
    (public / "test/truth.parquet").unlink()
    trig = pq.read_table(public / "test/triggers.parquet").drop(["label"])
    pq.write_table(trig, public / "test/triggers.parquet")
    sub = predictions(facts, "oracle")
    assert hint_eval.validate(sub, data=public).rows == len(sub)
    with pytest.raises(ScoringError, match="no labels"):
        hint_eval.score(sub, data=public)


def test_invalid_submission_raises_before_scoring(fake_release, facts):
    bad = predictions(facts, "oracle").drop(columns="p_neutral")
    with pytest.raises(SubmissionError, match="p_neutral"):
        hint_eval.score(bad, data=fake_release)


# --- the CLI -----------------------------------------------------------------------------------------------


def test_cli_describe_prints_columns_counts_and_an_example(fake_release):
    result = CliRunner().invoke(cli, ["describe", "--data", str(fake_release)])
    assert result.exit_code == 0, result.output
    assert "p_collaborative" in result.output and "a finite number in [0, 1]" in result.output
    total = int(release_facts(fake_release).frames.sum()) * 3
    assert f"complete submission (every frame; needed for MTCP): {total:,} rows" in result.output
    example = result.output.split("Example (three lines):\n")[1].splitlines()[:3]
    assert example[0] == "episode_id,frame,noise,p_adversarial,p_collaborative,p_neutral"
    assert all(len(line.split(",")) == 6 for line in example)


def test_cli_describe_without_the_dataset_still_describes_the_columns():
    result = CliRunner().invoke(cli, ["describe", "--data", "9.9"])
    assert result.exit_code == 0 and "not available here" in result.output and "episode_id" in result.output


def test_cli_validate_and_score(fake_release, facts, tmp_path):
    path = tmp_path / "pred.csv"
    predictions(facts, "random").to_csv(path, index=False)
    runner = CliRunner()
    ok = runner.invoke(cli, ["validate", str(path), "--data", str(fake_release)])
    assert ok.exit_code == 0 and "valid submission" in ok.output
    out = tmp_path / "results" / "summary.csv"
    scored = runner.invoke(cli, ["score", str(path), "--data", str(fake_release), "--out", str(out),
                                 "--bootstrap", "50"])
    assert scored.exit_code == 0, scored.output
    assert out.is_file() and out.with_suffix(".json").is_file()
    assert "reference" in scored.output and "accuracy" in scored.output


def test_cli_invalid_submission_exits_1_with_lines_and_writes_nothing(fake_release, facts, tmp_path):
    path = tmp_path / "pred.csv"
    bad = predictions(facts, "random")
    bad.loc[0, "p_neutral"] = 7.0
    bad.to_csv(path, index=False)
    out = tmp_path / "results" / "summary.csv"
    runner = CliRunner()
    for args in (["validate", str(path)], ["score", str(path), "--out", str(out)]):
        result = runner.invoke(cli, [*args, "--data", str(fake_release)])
        assert result.exit_code == 1
        assert "line 2, column p_neutral" in result.output and "Traceback" not in result.output
    assert not out.parent.exists()


def test_cli_usage_errors_exit_2(fake_release, tmp_path):
    runner = CliRunner()
    assert runner.invoke(cli, ["validate", str(tmp_path / "nope.csv")]).exit_code == 2
    path = tmp_path / "p.csv"
    path.write_text("x")
    assert runner.invoke(cli, ["score", str(path), "--bootstrap", "-1"]).exit_code == 2


def test_cli_unknown_dataset_exits_1(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("episode_id\n")
    result = CliRunner().invoke(cli, ["validate", str(path), "--data", "9.9"])
    assert result.exit_code == 1 and "'9.9'" in result.output and "Traceback" not in result.output


def test_latency_written_by_the_runner_is_marked_measured(fake_release, facts):
    meta = {"model": "m1", "modality": "lidar", "dataset_version": "fake",
            "latency": [{"device": "cpu", "mean_ms": 0.5, "measured_by": "hint-eval run"},
                        {"device": "gpu", "mean_ms": 0.1, "measured_by": "me"}]}
    res = hint_eval.score(predictions(facts, "oracle"), data=fake_release, meta=meta, bootstrap=0)
    latency = res.details[res.details["trigger_type"] == "all"].set_index("device")
    assert latency.loc["cpu", "source"] == "measured" and latency.loc["gpu", "source"] == "self-reported"
    assert list(latency["metric"]) == ["latency_ms_mean", "latency_ms_mean"]


@pytest.mark.parametrize("bad", [-1, 2.5, True, "100"])
def test_bad_bootstrap_counts_are_refused(fake_release, facts, bad):
    with pytest.raises(ScoringError, match=rf"The 'bootstrap' parameter of score must be an integer >= 0\. "
                                           rf"Got {re.escape(repr(bad))} instead\. It counts bootstrap resamples"):
        hint_eval.score(predictions(facts, "oracle"), data=fake_release, bootstrap=bad)
