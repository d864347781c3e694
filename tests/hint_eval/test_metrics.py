"""Metric code against hand-computed cases and against scikit-learn."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.metrics import accuracy_score, confusion_matrix, f1_score, precision_score, recall_score

from hint_eval.scoring import metrics as M
from hint_eval.scoring.bootstrap import cluster_sums, percentile_interval, resample_counts


@pytest.mark.parametrize("seed", range(8))
def test_classification_matches_sklearn_on_random_predictions(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 60))
    present = rng.choice(3, size=int(rng.integers(1, 4)), replace=False)  # some cells lack a class
    y_true = rng.choice(present, size=n)
    y_pred = rng.integers(0, 3, size=n)
    got = M.classification(M.confusion(y_true, y_pred))
    labels = sorted(set(y_true.tolist()))
    kw = {"labels": labels, "average": "macro", "zero_division": 0}
    assert got["accuracy"] == pytest.approx(accuracy_score(y_true, y_pred))
    assert got["precision"] == pytest.approx(precision_score(y_true, y_pred, **kw))
    assert got["recall"] == pytest.approx(recall_score(y_true, y_pred, **kw))
    assert got["f1"] == pytest.approx(f1_score(y_true, y_pred, **kw))
    per_class = f1_score(y_true, y_pred, labels=[0, 1, 2], average=None, zero_division=0)
    np.testing.assert_allclose(got["class_f1"], per_class)
    np.testing.assert_array_equal(M.confusion(y_true, y_pred), confusion_matrix(y_true, y_pred, labels=[0, 1, 2]))


def test_classification_is_batched_over_leading_axes():
    rng = np.random.default_rng(1)
    confs = rng.integers(0, 5, size=(4, 3, 3))
    batched = M.classification(confs)
    for i in range(4):
        single = M.classification(confs[i])
        assert batched["f1"][i] == pytest.approx(single["f1"])
    assert np.isnan(M.classification(np.zeros((3, 3)))["accuracy"])


def _one_episode(correct_frames, n_frames=40):
    correct = np.zeros((1, n_frames), bool)
    correct[0, list(correct_frames)] = True
    return correct, np.array([n_frames])


def test_mtcp_always_correct_is_zero_delay():
    correct, frames = _one_episode(range(40))
    delay, observed = M.time_to_correct(correct, frames, np.array([0, 0]), np.array([0, 20]))
    np.testing.assert_allclose(delay, [0.0, 0.0])
    assert observed.all()


def test_mtcp_always_wrong_is_censored_at_the_episode_end():
    correct, frames = _one_episode([])
    delay, observed = M.time_to_correct(correct, frames, np.array([0, 0]), np.array([0, 30]))
    np.testing.assert_allclose(delay, [4.0, 1.0])  # (40 - 0) / 10 and (40 - 30) / 10
    assert not observed.any()


def test_mtcp_flip_flopping_never_becomes_stable():
    correct, frames = _one_episode(range(0, 40, 2))  # correct every other frame
    delay, observed = M.time_to_correct(correct, frames, np.array([0]), np.array([10]))
    assert not observed[0]
    assert delay[0] == pytest.approx(3.0)
    assert M.flip_rate(correct.astype(np.int8), frames, np.array([0]), np.array([10]))[0] == pytest.approx(29 / 2.9)


def test_mtcp_late_correct_counts_from_the_trigger():
    correct, frames = _one_episode(range(27, 40))
    delay, observed = M.time_to_correct(correct, frames, np.array([0, 0, 0]), np.array([10, 27, 30]))
    np.testing.assert_allclose(delay, [1.7, 0.0, 0.0])
    assert observed.all()


def test_mtcp_run_must_lie_inside_the_episode():
    correct, frames = _one_episode(range(36, 40))  # four correct frames at the very end: not a run of five
    delay, observed = M.time_to_correct(correct, frames, np.array([0]), np.array([20]))
    assert not observed[0] and delay[0] == pytest.approx(2.0)
    correct, frames = _one_episode(range(35, 40))  # exactly five
    delay, observed = M.time_to_correct(correct, frames, np.array([0]), np.array([20]))
    assert observed[0] and delay[0] == pytest.approx(1.5)


def test_mtcp_uses_each_episodes_own_length():
    correct = np.zeros((2, 50), bool)
    correct[0, 30:] = True  # past episode 0's end (30 frames): must not count as a run
    correct[1, 42:50] = True
    frames = np.array([30, 50])
    delay, observed = M.time_to_correct(correct, frames, np.array([0, 1]), np.array([10, 10]))
    np.testing.assert_allclose(delay, [2.0, 3.2])
    np.testing.assert_array_equal(observed, [False, True])


def test_brier_and_log_loss_by_hand():
    proba = np.array([[0.8, 0.1, 0.1], [0.2, 0.5, 0.3]])
    label = np.array([0, 2])
    np.testing.assert_allclose(M.brier(proba, label), [0.06, 0.04 + 0.25 + 0.49])
    np.testing.assert_allclose(M.log_loss(proba, label), -np.log([0.8, 0.3]))


def test_resample_counts_are_seeded_and_sum_to_the_cluster_count():
    a = resample_counts(7, 50, seed=3, cell="spatial/3")
    assert a.shape == (50, 7) and (a.sum(axis=1) == 7).all()
    np.testing.assert_array_equal(a, resample_counts(7, 50, seed=3, cell="spatial/3"))
    assert not np.array_equal(a, resample_counts(7, 50, seed=4, cell="spatial/3"))
    assert not np.array_equal(a, resample_counts(7, 50, seed=3, cell="temporal/5"))


def test_percentile_interval_matches_numpy_and_skips_undefined():
    rng = np.random.default_rng(0)
    samples = rng.normal(size=(999, 3))
    samples[:100, 1] = np.nan
    samples[:, 2] = np.nan
    lo, hi = percentile_interval(samples)
    np.testing.assert_allclose([lo[0], hi[0]], np.quantile(samples[:, 0], [0.025, 0.975]))
    np.testing.assert_allclose([lo[1], hi[1]], np.quantile(samples[100:, 1], [0.025, 0.975]))
    assert np.isnan(lo[2]) and np.isnan(hi[2])


def test_vectorized_cluster_bootstrap_equals_a_loop_over_resamples():
    rng = np.random.default_rng(5)
    cluster = rng.integers(0, 6, size=20)
    correct = rng.random(20) < 0.6
    sums = cluster_sums(cluster, np.column_stack([correct, np.ones(20)]), 6)
    counts = resample_counts(6, 200, seed=0, cell="x")
    vectorized = (counts @ sums)[:, 0] / (counts @ sums)[:, 1]
    for b in range(0, 200, 37):
        picked = np.repeat(np.arange(6), counts[b].astype(int))
        rows = np.concatenate([np.flatnonzero(cluster == c) for c in picked])
        assert vectorized[b] == pytest.approx(correct[rows].mean())
