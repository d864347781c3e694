"""The early-recognition rows of ``hint_eval.score`` end to end on the fake release: hand-computed predictors,
missing frames, the per-class breakdown and the bootstrap intervals."""

from __future__ import annotations

import numpy as np
import pytest

import hint_eval
from hint_eval.scoring import score as scoring
from tests.hint_eval.submission_utils import PROBA, predictions, release_facts

B = 200
HM_PERFECT = 2 * 0.96 / 1.96  # commit at frame 4 (t = 0.4 s): earliness 0.96, accuracy 1


@pytest.fixture(scope="module")
def facts(fake_release):
    return release_facts(fake_release)


@pytest.fixture(scope="module")
def oracle(fake_release, facts):
    return hint_eval.score(predictions(facts, "oracle"), data=fake_release, bootstrap=B)


def _v(res, metric, ttype, tvalue=None, noise=0.0):
    return res.value(metric, ttype, tvalue, noise)


def test_perfect_predictor(oracle):
    for noise in (0.0, 0.05, 0.1):
        assert _v(oracle, "accuracy_auc", "spatial", noise=noise) == 1.0
        assert _v(oracle, "accuracy_auc", "temporal", noise=noise) == 1.0
        assert _v(oracle, "commit_accuracy", "episode", noise=noise) == 1.0
        assert _v(oracle, "commit_earliness", "episode", noise=noise) == pytest.approx(0.96)
        assert _v(oracle, "commit_hm", "episode", noise=noise) == pytest.approx(HM_PERFECT)
    d = oracle.details
    assert np.allclose(d.loc[d["metric"] == "stable_wrong_rate", "value"], 0.0)
    assert np.allclose(d.loc[d["metric"] == "ece", "value"], 0.2)  # confidence 0.8, always right
    for label in ("adversarial", "collaborative", "neutral"):
        assert _v(oracle, f"recall_{label}", "episode") == 1.0


def test_model_that_locks_on_the_wrong_class(fake_release, facts):
    res = hint_eval.score(predictions(facts, "wrong"), data=fake_release, bootstrap=B)
    d = res.details
    assert np.allclose(d.loc[d["metric"] == "stable_wrong_rate", "value"], 1.0)
    assert np.allclose(d.loc[d["metric"] == "ece", "value"], 0.8)
    assert _v(res, "accuracy_auc", "temporal") == 0.0
    assert _v(res, "commit_accuracy", "episode") == 0.0
    assert _v(res, "commit_earliness", "episode") == pytest.approx(0.96)
    assert _v(res, "commit_hm", "episode") == 0.0


def test_late_switch_area_lock_and_commit(fake_release, facts):
    res = hint_eval.score(predictions(facts, "late:70"), data=fake_release, bootstrap=B)
    # temporal accuracy 0, 0, 0, 1, 1 at 1, 3, 5, 7, 9 s: area (2 * 0.5 + 2 * 1) / 8
    assert _v(res, "accuracy_auc", "temporal") == pytest.approx(3 / 8)
    assert _v(res, "stable_wrong_rate", "temporal", 1) == 1.0  # from frame 10 it first locks on the wrong class
    assert _v(res, "stable_wrong_rate", "temporal", 7) == 0.0
    assert _v(res, "commit_accuracy", "episode") == 0.0  # commits on the wrong class at frame 4


def test_constant_predictor(fake_release, facts):
    sub = predictions(facts, "oracle")
    sub[PROBA] = [0.8, 0.1, 0.1]  # always adversarial
    res = hint_eval.score(sub, data=fake_release, bootstrap=B)
    trig = facts.triggers
    cell = trig[(trig["trigger_type"] == "spatial") & (trig["trigger_value"] == 4)]
    share = float((cell["label"] == 0).mean())
    assert _v(res, "accuracy", "spatial", 4) == pytest.approx(share)
    assert _v(res, "stable_wrong_rate", "spatial", 4) == pytest.approx(1 - share)
    assert _v(res, "ece", "spatial", 4) == pytest.approx(abs(share - 0.8))
    assert _v(res, "commit_accuracy", "episode") == pytest.approx(float((facts.labels == 0).mean()))
    assert _v(res, "recall_adversarial", "episode") == 1.0 and _v(res, "recall_neutral", "episode") == 0.0
    temporal = [float((trig.loc[(trig["trigger_type"] == "temporal") & (trig["trigger_value"] == t), "label"] == 0)
                      .mean()) for t in (1, 3, 5, 7, 9)]
    assert _v(res, "accuracy_auc", "temporal") == pytest.approx(np.trapezoid(temporal, [1, 3, 5, 7, 9]) / 8)


def test_trigger_frames_only_leaves_commitment_and_stable_wrong_missing_not_zero(fake_release, facts):
    res = hint_eval.score(predictions(facts, "oracle", frames="triggers"), data=fake_release, bootstrap=B)
    d = res.details
    gone = d[d["metric"].isin(["stable_wrong_rate", "commit_accuracy", "commit_earliness", "commit_hm"])
             | ((d["trigger_type"] == "episode") & d["metric"].str.startswith("recall_"))]
    assert len(gone) > 0 and gone["value"].isna().all() and gone["ci_low"].isna().all()
    assert gone["note"].str.startswith("missing").all()
    assert d.loc[(d["trigger_type"] == "episode") & (d["metric"] == "commit_hm"), "note"].str.contains(
        "first 10 s").all()
    assert _v(res, "accuracy_auc", "spatial") == 1.0 and _v(res, "ece", "reference") == pytest.approx(0.2)


def test_one_missing_frame_in_the_first_10_s_makes_only_the_commitment_missing(fake_release, facts):
    sub = predictions(facts, "oracle")
    sub = sub[~((sub["frame"] == 100) & (sub["noise"] == 0.0) & (sub["episode_id"] == facts.episodes[0]))]
    res = hint_eval.score(sub, data=fake_release, bootstrap=0)
    assert np.isnan(_v(res, "commit_hm", "episode", noise=0.0))
    assert "1 of 12 test episodes" in res.notes.set_index(["metric", "noise"]).loc[("commit_hm", 0.0), "note"]
    assert _v(res, "commit_hm", "episode", noise=0.05) == pytest.approx(HM_PERFECT)


def test_intervals_contain_the_point_and_are_seeded(fake_release, facts):
    sub = predictions(facts, "random", seed=4)
    a = hint_eval.score(sub, data=fake_release, bootstrap=B, seed=3).details
    b = hint_eval.score(sub, data=fake_release, bootstrap=B, seed=3).details
    new = a[a["metric"].isin(["accuracy_auc", "stable_wrong_rate", "ece", "commit_accuracy", "commit_earliness",
                              "commit_hm"])]
    assert len(new) > 0 and new["ci_low"].notna().all()
    assert ((new["ci_low"] <= new["ci_high"]) & (new["ci_high"] > new["ci_low"])).any()
    assert ((new["ci_low"] <= new["value"] + 0.05) & (new["value"] <= new["ci_high"] + 0.05)).all()
    assert a[["value", "ci_low", "ci_high"]].equals(b[["value", "ci_low", "ci_high"]])


def test_recall_of_a_class_without_snapshots_is_missing_with_a_note():
    sums = np.zeros(scoring._WIDTH)
    sums[0] = 3  # three adversarial snapshots predicted adversarial; no collaborative or neutral ones
    sums[scoring._N] = 3
    point = scoring._metrics(sums)
    rows = {r["metric"]: r for r in scoring._metric_rows(point, {}, "spatial", 1.0, 0.0, {})}
    assert rows["recall_adversarial"]["value"] == 1.0 and rows["recall_adversarial"]["note"] == ""
    assert np.isnan(rows["recall_neutral"]["value"]) and "no neutral snapshot" in rows["recall_neutral"]["note"]
    assert rows["support_neutral"]["value"] == 0.0


def test_every_cell_has_the_complete_per_class_breakdown(oracle):
    d = oracle.details
    cells = d[d["trigger_type"].isin(["spatial", "temporal", "reference", "episode"])
              & ~d["metric"].isin(["accuracy_auc", "hard_accuracy"])]
    for _, cell in cells.groupby(["trigger_type", "trigger_value", "noise"], dropna=False):
        metrics = set(cell["metric"])
        for label in ("adversarial", "collaborative", "neutral"):
            assert {f"recall_{label}", f"support_{label}"} <= metrics
        recall = cell.set_index("metric")
        for label in ("adversarial", "collaborative", "neutral"):
            assert np.isnan(recall.loc[f"recall_{label}", "value"]) == (recall.loc[f"support_{label}", "value"] == 0)
