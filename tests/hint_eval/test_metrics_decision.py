"""Decision metrics (issue 22): the confident commitment, the decision cost over alpha, the per-episode hard
accuracy and the flip rate, each on a small case computed by hand."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from hint_eval.scoring import metrics as M
from hint_eval.scoring import score as scoring
from hint_eval.scoring.example import toy_case, toy_metrics


def _row(*segments):
    """One episode's dense row from (value, length) segments."""
    return np.concatenate([np.full(n, v) for v, n in segments])[None, :]


# ---- the confident commitment ----------------------------------------------------------------------------------------
def test_confident_commit_waits_for_five_confident_equal_frames():
    pred = _row((1, 120)).astype(np.int8)
    conf = _row((0.6, 20), (0.95, 100))
    frames = np.array([120])
    assert M.commitment(pred, frames, confidence=conf, tau=0.5)[0][0] == 4  # every frame is confident enough
    assert M.commitment(pred, frames, confidence=conf, tau=0.9)[0][0] == 24  # frames 20-24 are the first five
    assert M.commitment(pred, frames, confidence=conf, tau=0.6)[0][0] == 4  # "at or above" tau


def test_a_confidence_dip_restarts_the_run_and_never_confident_falls_back_to_frame_100():
    pred = _row((2, 120)).astype(np.int8)
    dip = _row((0.9, 3), (0.4, 1), (0.9, 116))  # frame 3 breaks the run: frames 4-8 complete it
    assert M.commitment(pred, np.array([120]), confidence=dip, tau=0.7)[0][0] == 8
    timid = np.full((1, 120), 0.55)
    frame, cls = M.commitment(pred, np.array([120]), confidence=timid, tau=0.7)
    assert (frame[0], cls[0]) == (100, 2) and M.earliness(frame)[0] == 0.0


def test_confident_and_changing_class_is_not_a_commit():
    flicker = np.tile(np.array([0, 1], np.int8), 60)[None, :]
    frame, cls = M.commitment(flicker, np.array([120]), confidence=np.full((1, 120), 0.99), tau=0.9)
    assert (frame[0], cls[0]) == (100, 0)


@pytest.mark.parametrize("seed", range(3))
def test_a_threshold_at_or_below_one_third_is_the_plain_rule(seed):
    rng = np.random.default_rng(seed)
    pred = rng.integers(0, 2, (20, 150)).astype(np.int8)
    conf = rng.uniform(1 / 3, 1.0, (20, 150))
    frames = np.full(20, 150)
    plain = M.commitment(pred, frames)
    for got, want in zip(M.commitment(pred, frames, confidence=conf, tau=1 / 3), plain, strict=True):
        np.testing.assert_array_equal(got, want)


# ---- decision cost ---------------------------------------------------------------------------------------------------
def test_decision_cost_takes_the_cheapest_rule_at_each_alpha():
    # rule 0: wrong 2/3 of the time, commits after 0.5 s; rule 1: wrong 1/3, after 6 s
    error, delay = np.array([2 / 3, 1 / 3]), np.array([0.5, 6.0])
    got = M.decision_cost(error, delay)
    want = [min(2 / 3 + a * 0.5, 1 / 3 + a * 6.0) for a in (0.001, 0.01, 0.1)]
    np.testing.assert_allclose(got, want)
    assert got[2] == pytest.approx(2 / 3 + 0.05)  # at 0.1 per second waiting 6 s costs more than the errors saved
    assert M.cost_area(got) == pytest.approx((want[0] + 2 * want[1] + want[2]) / 4)


def test_decision_cost_of_a_perfect_instant_model_is_its_delay_price():
    costs = M.decision_cost(np.array([0.0]), np.array([0.4]))
    np.testing.assert_allclose(costs, [0.0004, 0.004, 0.04])
    assert M.cost_area(costs) == pytest.approx((0.0004 + 0.008 + 0.04) / 4)


def test_decision_cost_resamples_broadcast():
    error = np.array([[0.5, 0.2], [0.1, 0.3]])  # two resamples, two rules
    delay = np.array([[1.0, 9.0], [2.0, 0.0]])
    got = M.decision_cost(error, delay, alphas=(0.1,))
    np.testing.assert_allclose(got[:, 0], [min(0.6, 1.1), min(0.3, 0.3)])


# ---- hard accuracy and flip rate -------------------------------------------------------------------------------------
def test_hard_correct_needs_every_snapshot_of_the_episode():
    code = np.array([0, 0, 1, 1, 1, 3])
    correct = np.array([True, True, True, False, True, True])
    has, hard = M.hard_correct(code, correct, 4)
    np.testing.assert_array_equal(has, [True, True, False, True])
    np.testing.assert_array_equal(hard, [True, False, False, True])
    point, boot, n = M.hard_accuracy_samples(code, correct, 4, np.array([[2.0, 1.0, 0.0, 0.0]]))
    assert (point, n) == (pytest.approx(2 / 3), 3) and boot[0] == pytest.approx(2 / 3)


def test_flip_rate_counts_changes_per_second_after_the_trigger():
    pred = _row((0, 20), (1, 10), (0, 30)).astype(np.int8)  # changes at frames 20 and 30; 60 frames
    got = M.flip_rate(pred, np.array([60]), np.array([0, 0]), np.array([0, 25]))
    np.testing.assert_allclose(got, [2 / 5.9, 1 / 3.4])  # (59 - 0) / 10 s and (59 - 25) / 10 s


# ---- the scorer's assembly on the worked example ---------------------------------------------------------------------
def test_the_scorers_episode_rows_equal_the_worked_example():
    toy, m = toy_case(), toy_metrics()
    frames = np.full(3, toy.pred.shape[1])
    ep = {"label": toy.labels}
    for tau in scoring.COMMIT_RULES:
        frame, cls = M.commitment(toy.pred, frames, confidence=None if tau is None else toy.confidence, tau=tau or 0)
        ep[f"commit_frame{scoring.tau_suffix(tau)}"], ep[f"commit_class{scoring.tau_suffix(tau)}"] = frame, cls
    code = np.array([s[0] for s in toy.snapshots])
    correct = toy.pred[code, [s[3] for s in toy.snapshots]] == toy.labels[code]
    stats = scoring._commit_stats(pd.DataFrame(ep), M.hard_correct(code, correct, 3))
    got = {k: float(v[0]) for k, v in scoring._commit_metrics(stats.sum(axis=0)).items()}
    assert got["commit_hm"] == pytest.approx(m["commit_hm"])
    assert got["commit_accuracy_tau0.7"] == pytest.approx(2 / 3) and got["commit_earliness_tau0.9"] == pytest.approx(
        0.28)
    assert got["commit_hm_tau_area"] == pytest.approx(m["tau_area"]["hm"])
    for alpha, cost in m["avg_cost"].items():
        assert got[f"avg_cost_alpha{alpha:g}"] == pytest.approx(cost)
    assert got["avg_cost_area"] == pytest.approx(m["avg_cost_area"])
    assert got["hard_accuracy"] == m["hard_accuracy"]["episode"] == 0.0
