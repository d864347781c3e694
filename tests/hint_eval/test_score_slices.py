"""Scenario slices (``hint-eval score --by``): the levels on hand-made truth, the slice rows against a hand count,
the errors for a slice the release cannot make, and the files written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

import hint_eval
from hint_eval.cli import cli
from hint_eval.errors import ScoringError
from hint_eval.scoring import slices as S
from hint_eval.scoring.results import slices_path
from hint_eval.submission.testset import TestSet
from tests.hint_eval.slice_utils import commit_frames, release_3_0_like, robot_offsets
from tests.hint_eval.submission_utils import PROBA, predictions, release_facts

B = 100


@pytest.fixture(scope="module")
def release3(fake_release, tmp_path_factory):
    return release_3_0_like(fake_release, tmp_path_factory.mktemp("release3"))


@pytest.fixture(scope="module")
def facts3(release3):
    return release_facts(release3)


def _testset(triggers: list[tuple[int, int]], frames: int, n_episodes: int) -> TestSet:
    trig = pd.DataFrame(triggers, columns=["code", "frame"])
    return TestSet("t", Path("."), np.array([f"e{i}" for i in range(n_episodes)], dtype=object),
                   np.full(n_episodes, frames), np.zeros(n_episodes, np.int8), trig, (0.0,))


# ---- levels on hand-made truth ---------------------------------------------------------------------------------------
def test_a_pause_counts_when_five_slow_frames_lie_in_the_window_before_the_trigger():
    x = np.zeros((3, 120))
    x[0] = np.concatenate([0.1 * np.arange(51), np.full(5, 5.0), 5.0 + 0.1 * np.arange(1, 65)])  # still at 51-55
    x[1] = np.concatenate([0.1 * np.arange(51), np.full(3, 5.0), 5.0 + 0.1 * np.arange(1, 67)])  # only 3 still frames
    x[2] = 0.1 * np.arange(120)
    truth = {"x_H": x, "y_H": np.zeros_like(x)}
    # (episode, trigger frame): ep 0 at 60 (window 31-60 holds 51-55), at 85 (window 56-85 does not), at 84
    # (window 55-84 has only 55 of the run); ep 1 at 60; ep 2 (always walking) at 60
    testset = _testset([(0, 60), (0, 85), (0, 84), (0, 59), (1, 60), (2, 60)], 120, 3)
    levels = S._pause(truth, testset)
    assert levels.names == ("walking", "paused")
    np.testing.assert_array_equal(levels.of_snapshot, [1, 0, 0, 1, 0, 0])
    # the run must lie inside the window: its last frame 55 must be at least trigger - 30 + 5
    assert S._pause(truth, _testset([(0, 80)], 120, 3)).of_snapshot[0] == 1
    assert S._pause(truth, _testset([(0, 81)], 120, 3)).of_snapshot[0] == 0


def test_walking_speed_is_the_median_over_moving_frames_and_terciles_split_at_one_and_two_thirds():
    x = np.stack([np.concatenate([0.12 * np.arange(60), np.full(60, 7.08)]),  # 1.2 m/s, then standing
                  0.08 * np.arange(120), 0.15 * np.arange(120)])
    levels = S._speed({"x_H": x, "y_H": np.zeros_like(x)}, _testset([(0, 10), (1, 10), (2, 10)], 120, 3))
    np.testing.assert_array_equal(levels.of_snapshot, [1, 0, 2])  # 1.2 is the middle of 0.8, 1.2, 1.5
    level, (q1, q2) = S.terciles(np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, np.nan]))
    assert (q1, q2) == pytest.approx((1 + 5 / 3, 1 + 10 / 3))
    np.testing.assert_array_equal(level, [0, 0, 1, 1, 2, 2, -1])


def test_a_fixed_layout_cannot_be_sliced(fake_release):
    with pytest.raises(ScoringError) as err:
        S.levels_for("layout", release_facts(fake_release))
    text = str(err.value)
    assert "same robot pose" in text and "3.0" in text and "pause or speed" in text and "\n" not in text


def test_a_missing_truth_column_names_it_and_the_versions_that_have_it(fake_release, facts3):
    with pytest.raises(ScoringError) as err:
        hint_eval.score(predictions(release_facts(fake_release), "oracle"), data=fake_release, by=["commitment"])
    text = str(err.value)
    assert "'commit_frame'" in text and "test/truth.parquet" in text and "3.0" in text and "1.0, 2.0" in text
    assert "\n" not in text


# ---- slice rows on a 3.0-like release --------------------------------------------------------------------------------
def test_commitment_slice_accuracy_equals_a_hand_count(release3, facts3):
    sub = predictions(facts3, "oracle")
    sub[PROBA] = [0.8, 0.1, 0.1]  # always adversarial
    res = hint_eval.score(sub, data=release3, bootstrap=B, by=["commitment"])
    s = res.slices
    assert set(s["by"]) == {"commitment"} and list(dict.fromkeys(s["level"])) == ["early", "mid", "late"]
    seconds = commit_frames(facts3.n_episodes) / 10
    q1, q2 = np.quantile(seconds, [1 / 3, 2 / 3])
    trig = facts3.triggers
    level_of_episode = np.searchsorted([q1, q2], seconds, side="left")
    for index, name in enumerate(("early", "mid", "late")):
        mine = trig[level_of_episode[trig["code"].to_numpy()] == index]
        ref = mine[((mine["trigger_type"] == "spatial") & (mine["trigger_value"] == 3))
                   | ((mine["trigger_type"] == "temporal") & (mine["trigger_value"] == 5))]
        row = s[(s["level"] == name) & (s["noise"] == 0.0) & (s["trigger_type"] == "reference")].iloc[0]
        assert row["value"] == pytest.approx(float((ref["label"] == 0).mean()))
        assert row["n"] == len(ref) and row["episodes"] == mine["code"].nunique()
        assert row["ci_low"] <= row["value"] <= row["ci_high"]
        auc = s[(s["level"] == name) & (s["noise"] == 0.0) & (s["metric"] == "accuracy_auc")]
        assert set(auc["trigger_type"]) == {"spatial", "temporal"} and auc["value"].between(0, 1).all()
    assert s.loc[s["level"] == "early", "range"].iloc[0].startswith("<= ")


def test_layout_slice_on_a_drawn_layout_and_an_oracle_is_right_everywhere(release3, facts3):
    res = hint_eval.score(predictions(facts3, "oracle"), data=release3, bootstrap=B, by=["layout", "pause"])
    s = res.slices
    assert list(dict.fromkeys(s["by"])) == ["layout", "pause"]
    assert (s["value"] == 1.0).all()
    layout = s[(s["by"] == "layout") & (s["noise"] == 0.0) & (s["trigger_type"] == "reference")]
    offsets = np.abs(robot_offsets(facts3.n_episodes) - np.median(robot_offsets(facts3.n_episodes)))
    assert layout["episodes"].sum() == facts3.n_episodes and len(layout) == 3
    assert layout.iloc[0]["range"].startswith(f"<= {np.quantile(offsets, 1 / 3):.2f} m")


def test_slices_are_written_beside_the_summary_and_removed_by_a_rescore_without(release3, facts3, tmp_path):
    sub = predictions(facts3, "random")
    out = tmp_path / "r" / "summary.csv"
    hint_eval.score(sub, data=release3, bootstrap=0, by=["speed"], model="m").write(out)
    table = pd.read_csv(slices_path(out))
    assert list(table.columns[:13]) == ["model", *S.SLICE_COLUMNS] and set(table["model"]) == {"m"}
    assert {"dataset_version", "manifest_sha256", "seed"} <= set(table.columns)
    import json

    twin = json.loads(out.with_suffix(".json").read_text())
    assert len(twin["slices"]) == len(table)
    hint_eval.score(sub, data=release3, bootstrap=0, model="m").write(out)
    assert not slices_path(out).exists() and json.loads(out.with_suffix(".json").read_text())["slices"] == []


def test_cli_by_writes_slices_and_refuses_what_the_release_lacks(fake_release, release3, facts3, tmp_path):
    path = tmp_path / "pred.csv"
    predictions(facts3, "random").to_csv(path, index=False)
    out = tmp_path / "o" / "summary.csv"
    runner = CliRunner()
    ok = runner.invoke(cli, ["score", str(path), "--data", str(release3), "--out", str(out), "--bootstrap", "20",
                             "--by", "commitment", "--by", "speed"])
    assert ok.exit_code == 0, ok.output
    assert slices_path(out).is_file() and "slices (noise 0)" in ok.output and "commitment early" in ok.output
    refused = runner.invoke(cli, ["score", str(path), "--data", str(fake_release), "--out", str(tmp_path / "x.csv"),
                                  "--by", "commitment"])
    assert refused.exit_code == 1 and "commit_frame" in refused.output and "Traceback" not in refused.output
    assert not (tmp_path / "x.csv").exists()
    assert runner.invoke(cli, ["score", str(path), "--by", "weather"]).exit_code == 2


def test_the_cli_offers_exactly_the_declared_slices():
    from hint_eval.cli.submission import SLICE_NAMES

    assert tuple(S.SLICES) == SLICE_NAMES
