"""The decision rows of ``hint_eval.score`` (issue 22) end to end on the fake release: a model that commits at
once at chance against one that waits and is right, the hard accuracy by hand, and missing frames."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import hint_eval
from hint_eval.scoring import metrics as M
from tests.hint_eval.submission_utils import PROBA, predictions, release_facts

B = 200


@pytest.fixture(scope="module")
def facts(fake_release):
    return release_facts(fake_release)


def _model(facts, wrong_until: int, early_confidence: float, shift: np.ndarray | None = None) -> pd.DataFrame:
    """Every frame at every noise level: a wrong class (label + 1) with ``early_confidence`` before frame
    ``wrong_until``, then the label with 0.95; ``shift`` (per episode) replaces the label by label + shift."""
    sub = predictions(facts, "oracle")
    code = facts.codes(sub["episode_id"].to_numpy())
    label = facts.labels[code].astype(int)
    target = (label + (0 if shift is None else shift[code])) % 3
    early = sub["frame"].to_numpy() < wrong_until
    cls = np.where(early, (label + 1) % 3, target)
    conf = np.where(early, early_confidence, 0.95)
    proba = np.repeat(((1 - conf) / 2)[:, None], 3, axis=1)
    proba[np.arange(len(sub)), cls] = conf
    sub[PROBA] = proba
    return sub


def _v(res, metric, ttype="episode", noise=0.0):
    return res.value(metric, ttype, None, noise)


def test_waiting_and_right_beats_committing_at_once_at_chance(fake_release, facts):
    # instant: confident (0.95) from frame 0 on a class that is right for one episode in three
    shift = np.arange(facts.n_episodes) % 3
    instant = hint_eval.score(_model(facts, 0, 0.95, shift), data=fake_release, bootstrap=B)
    # waits: unsure (0.45) and wrong for 3 s, then sure and right
    waits = hint_eval.score(_model(facts, 30, 0.45), data=fake_release, bootstrap=B)
    chance = float(np.mean(shift == 0))
    assert _v(instant, "commit_accuracy") == pytest.approx(chance)
    for tau in (0.5, 0.7, 0.9):
        assert _v(instant, f"commit_earliness_tau{tau:g}") == pytest.approx(0.96)  # frame 4 at every tau
        assert _v(waits, f"commit_accuracy_tau{tau:g}") == 1.0
        assert _v(waits, f"commit_earliness_tau{tau:g}") == pytest.approx(0.66)  # frames 30-34 -> t = 3.4 s
    # the plain rule commits the waiting model on its early wrong class: it ranks the instant one higher
    assert _v(waits, "commit_hm") == 0.0 < _v(instant, "commit_hm")
    hm_waits = 2 * 0.66 / 1.66
    assert _v(waits, "commit_hm_tau_area") == pytest.approx(hm_waits)
    assert _v(instant, "commit_hm_tau_area") == pytest.approx(2 * chance * 0.96 / (chance + 0.96))
    assert _v(waits, "commit_hm_tau_area") > _v(instant, "commit_hm_tau_area")
    # cost: the waiting model's cheapest rule is a confident one, 0 errors + alpha x 3.4 s
    for alpha in (0.001, 0.01, 0.1):
        assert _v(waits, f"avg_cost_alpha{alpha:g}") == pytest.approx(alpha * 3.4)
        assert _v(instant, f"avg_cost_alpha{alpha:g}") == pytest.approx(1 - chance + alpha * 0.4)
    assert _v(waits, "avg_cost_area") == pytest.approx(3.4 * (0.001 + 0.02 + 0.1) / 4)
    assert _v(waits, "avg_cost_area") < _v(instant, "avg_cost_area")


def test_hard_accuracy_is_every_snapshot_of_an_episode_by_hand(fake_release, facts):
    res = hint_eval.score(predictions(facts, "random", seed=7), data=fake_release, bootstrap=B)
    snaps = res.snapshot_predictions
    at0 = snaps[snaps["noise"] == 0.0]
    for ttype, rows in (("spatial", at0[at0["trigger_type"] == "spatial"]),
                        ("temporal", at0[at0["trigger_type"] == "temporal"]), ("episode", at0)):
        by_hand = rows.groupby("episode_id")["correct"].all()
        assert _v(res, "hard_accuracy", ttype) == pytest.approx(by_hand.mean())
        row = res.details[(res.details["metric"] == "hard_accuracy") & (res.details["trigger_type"] == ttype)
                          & (res.details["noise"] == 0.0)].iloc[0]
        assert row["n"] == len(by_hand) and row["ci_low"] <= row["value"] <= row["ci_high"]


def test_flip_rate_is_reported_in_every_cell_from_the_trigger(fake_release, facts):
    res = hint_eval.score(_model(facts, 30, 0.45), data=fake_release, bootstrap=0)
    trig = facts.triggers
    cell = trig[(trig["trigger_type"] == "temporal") & (trig["trigger_value"] == 1)]  # frame 10: one change at 30
    span = (facts.frames[cell["code"].to_numpy()] - 1 - 10) / 10
    assert res.value("flip_rate", "temporal", 1, 0.0) == pytest.approx(float(np.mean(1 / span)))
    assert res.value("flip_rate", "temporal", 5, 0.0) == 0.0  # after frame 30 nothing changes


def test_without_the_first_10_s_the_decision_rows_are_missing_and_hard_accuracy_is_not(fake_release, facts):
    res = hint_eval.score(predictions(facts, "oracle", frames="triggers"), data=fake_release, bootstrap=B)
    d = res.details
    episode = d[(d["trigger_type"] == "episode") & (d["noise"] == 0.0)].set_index("metric")
    for metric in ("commit_hm_tau_area", "commit_accuracy_tau0.7", "avg_cost_alpha0.01", "avg_cost_area"):
        assert np.isnan(episode.loc[metric, "value"]) and "first 10 s" in episode.loc[metric, "note"], metric
    assert episode.loc["hard_accuracy", "value"] == 1.0 and episode.loc["hard_accuracy", "note"] == ""


def test_the_summary_names_every_decision_metric_once_per_noise(fake_release, facts):
    res = hint_eval.score(predictions(facts, "oracle"), data=fake_release, bootstrap=0)
    episode = res.summary[res.summary["trigger_type"] == "episode"]
    names = [f"commit_{m}_tau{t:g}" for t in M.COMMIT_TAUS for m in ("accuracy", "earliness", "hm")]
    names += [f"commit_{m}_tau_area" for m in ("accuracy", "earliness", "hm")]
    names += ["avg_cost_alpha0.001", "avg_cost_alpha0.01", "avg_cost_alpha0.1", "avg_cost_area", "hard_accuracy"]
    counts = episode["metric"].value_counts()
    assert all(counts.get(n) == len(facts.noise_levels) for n in names)
