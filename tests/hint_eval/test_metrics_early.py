"""Early-recognition metrics (accuracy AUC, stable-wrong rate, ECE, commitment) on hand-computed cases and
against numpy / scikit-learn."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.calibration import calibration_curve

from hint_eval.scoring import metrics as M


# ---- accuracy_auc ----------------------------------------------------------------------------------------------------
def test_accuracy_auc_by_hand():
    # (1 * (0.2 + 0.4) / 2 + 2 * (0.4 + 1.0) / 2) / (3 - 1) = (0.3 + 1.4) / 2
    assert M.accuracy_auc(np.array([1, 2, 3 + 1]), np.array([0.2, 0.4, 1.0]))[()] == pytest.approx(
        (1 * 0.3 + 2 * 0.7) / 3)
    assert M.accuracy_auc(np.array([1, 2, 3]), np.array([0.2, 0.4, 1.0]))[()] == pytest.approx((0.3 + 0.7) / 2)


@pytest.mark.parametrize("constant", [0.0, 1 / 3, 1.0])
def test_accuracy_auc_of_a_flat_curve_is_its_level(constant):
    assert M.accuracy_auc(np.array([1, 3, 5, 7, 9]), np.full(5, constant))[()] == pytest.approx(constant)


@pytest.mark.parametrize("seed", range(5))
def test_accuracy_auc_matches_numpy_trapezoid_over_the_values_with_snapshots(seed):
    rng = np.random.default_rng(seed)
    values = np.array([1, 2, 3, 4, 5])
    acc = rng.random((20, 5))
    acc[rng.random((20, 5)) < 0.3] = np.nan  # values without snapshots in some resamples
    got = M.accuracy_auc(values, acc)
    for row, value in zip(acc, got, strict=True):
        keep = np.isfinite(row)
        if keep.sum() < 2:
            assert np.isnan(value)
        else:
            v = values[keep]
            assert value == pytest.approx(np.trapezoid(row[keep], v) / (v[-1] - v[0]))


def test_accuracy_auc_with_one_value_is_undefined_not_zero():
    assert np.isnan(M.accuracy_auc(np.array([1, 2, 3]), np.array([np.nan, 0.5, np.nan]))[()])


# ---- stable_wrong ----------------------------------------------------------------------------------------------------
def _pred(segments, width=None):
    """A one-episode dense prediction row from (class, length) segments; -1 marks a missing frame."""
    row = np.concatenate([np.full(n, c) for c, n in segments]).astype(np.int8)
    if width is not None:
        row = np.concatenate([row, np.full(width - row.size, -1, np.int8)])
    return row[None, :]


def test_stable_wrong_perfect_wrong_locker_and_late_switch():
    code, start = np.array([0]), np.array([0])
    assert not M.stable_wrong(_pred([(2, 40)]), code, start, np.array([2]))[0]  # perfect
    assert M.stable_wrong(_pred([(1, 40)]), code, start, np.array([2]))[0]  # locks on the wrong class
    # wrong for 5 frames then right: the first run of five equal predictions is the wrong one
    assert M.stable_wrong(_pred([(1, 5), (2, 35)]), code, start, np.array([2]))[0]
    # wrong for 4 frames then right: no run of five wrong, the first run is the right class
    assert not M.stable_wrong(_pred([(1, 4), (2, 36)]), code, start, np.array([2]))[0]
    # from a later trigger frame only the frames at or after it count
    assert not M.stable_wrong(_pred([(1, 10), (2, 30)]), code, np.array([10]), np.array([2]))[0]


def test_stable_wrong_constant_predictor_is_wrong_for_every_other_class():
    pred = np.zeros((3, 30), np.int8)  # always adversarial
    got = M.stable_wrong(pred, np.array([0, 1, 2]), np.array([0, 0, 0]), np.array([0, 1, 2]))
    np.testing.assert_array_equal(got, [False, True, True])


def test_stable_wrong_flicker_and_runs_past_the_end_or_over_gaps_are_not_locks():
    flicker = np.tile(np.array([0, 1], np.int8), 20)[None, :]
    assert not M.stable_wrong(flicker, np.array([0]), np.array([0]), np.array([2]))[0]
    # four wrong frames, then the episode ends (-1 past the end): no run inside the episode
    assert not M.stable_wrong(_pred([(0, 6), (1, 4)], width=20), np.array([0]), np.array([6]), np.array([2]))[0]
    # a missing frame (-1) breaks a run
    gap = _pred([(1, 3), (-1, 1), (1, 3), (2, 10)])
    assert not M.stable_wrong(gap, np.array([0]), np.array([0]), np.array([2]))[0]
    cls, locked = M.first_lock(gap, np.array([0]), np.array([0]))
    assert locked[0] and cls[0] == 2


# ---- ECE ---------------------------------------------------------------------------------------------------------
def test_ece_perfect_and_hand_computed():
    assert M.ece(np.ones(10), np.ones(10, bool)) == 0.0
    # bin (0.8, 0.867]: confidences 0.85, 0.85, correct 1 of 2 -> |0.5 - 0.85| * 2 / 4
    # bin (0.6, 0.667]: confidence 0.65, 0.65, correct 2 of 2 -> |1 - 0.65| * 2 / 4
    conf = np.array([0.85, 0.85, 0.65, 0.65])
    assert M.ece(conf, np.array([1, 0, 1, 1], bool)) == pytest.approx((0.35 * 2 + 0.35 * 2) / 4)


def test_ece_of_a_uniform_predictor_is_the_gap_to_one_third():
    # p = (1/3, 1/3, 1/3): top probability 1/3, argmax class 0 (ties go low); accurate on 1 of 3 labels
    conf = np.full(9, 1 / 3)
    correct = np.array([1, 0, 0] * 3, bool)
    assert M.ece(conf, correct) == pytest.approx(0.0, abs=1e-12)
    assert M.ece(conf, np.zeros(9, bool)) == pytest.approx(1 / 3)


def test_ece_bins_put_edges_in_the_lower_bin_like_scikit_learn():
    edges = np.linspace(0, 1, 16)
    np.testing.assert_array_equal(M.ece_bin(edges), [0, *range(15)])


@pytest.mark.parametrize("seed", range(5))
def test_ece_matches_scikit_learn_calibration_curve(seed):
    rng = np.random.default_rng(seed)
    conf = rng.uniform(1 / 3, 1, size=300)
    conf[:20] = np.round(conf[:20] * 15) / 15  # some on bin edges
    correct = rng.random(300) < conf
    prob_true, prob_pred = calibration_curve(correct, conf, n_bins=15, strategy="uniform")
    counts = np.bincount(M.ece_bin(conf), minlength=15)  # calibration_curve returns no counts
    reference = np.sum(np.abs(prob_true - prob_pred) * counts[counts > 0]) / conf.size
    assert M.ece(conf, correct) == pytest.approx(reference)
    rel = M.reliability(conf, correct)
    np.testing.assert_allclose([a for a in rel["accuracy"] if a is not None], prob_true)
    np.testing.assert_allclose([c for c in rel["confidence"] if c is not None], prob_pred)


def test_bootstrapped_ece_from_sums_equals_direct_ece():
    rng = np.random.default_rng(2)
    conf = rng.uniform(0.34, 1, 50)
    correct = rng.random(50) < 0.6
    gaps = M.calibration_gaps(conf, correct)
    assert M.ece_from_sums(gaps.sum(axis=0), np.array(50.0)) == pytest.approx(M.ece(conf, correct))
    pick = rng.integers(0, 50, 50)
    weights = np.bincount(pick, minlength=50).astype(float)
    assert M.ece_from_sums(weights @ gaps, weights.sum()) == pytest.approx(M.ece(conf[pick], correct[pick]))


# ---- commitment --------------------------------------------------------------------------------------------------
def test_commit_of_a_perfect_constant_predictor_is_at_frame_4():
    frame, cls = M.commitment(np.full((2, 600), 1, np.int8), np.array([600, 600]))
    np.testing.assert_array_equal(frame, [4, 4])
    np.testing.assert_array_equal(cls, [1, 1])
    np.testing.assert_allclose(M.earliness(frame), [0.96, 0.96])


def test_commit_after_a_switch_and_the_fallback_at_10_s():
    frame, cls = M.commitment(_pred([(0, 3), (2, 597)]), np.array([600]))
    assert frame[0] == 7 and cls[0] == 2  # frames 3..7 equal: commits at 7
    flicker = np.tile(np.array([0, 1], np.int8), 300)[None, :]
    frame, cls = M.commitment(flicker, np.array([600]))
    assert frame[0] == 100 and cls[0] == 0  # frame 100 (even) predicts class 0
    assert M.earliness(frame)[0] == 0.0
    # a run that completes exactly at frame 100 commits there too; one completing at 101 does not count
    late = np.concatenate([flicker[0, :96], np.full(504, 2, np.int8)])[None, :]
    assert tuple(x[0] for x in M.commitment(late, np.array([600]))) == (100, 2)
    later = np.concatenate([flicker[0, :97], np.full(503, 2, np.int8)])[None, :]
    assert tuple(x[0] for x in M.commitment(later, np.array([600]))) == (100, 2)
    assert M.commitment(later[:, :101], np.array([101]))[0][0] == 100


def test_commit_in_an_episode_shorter_than_10_s_falls_back_to_its_last_frame():
    flicker = np.tile(np.array([0, 1], np.int8), 25)[None, :]
    frame, cls = M.commitment(flicker, np.array([50]))
    assert frame[0] == 49 and cls[0] == 1


def test_harmonic_mean():
    np.testing.assert_allclose(M.harmonic_mean(np.array([1.0, 0.5, 0.0, 0.0]), np.array([0.96, 0.5, 0.9, 0.0])),
                               [2 * 0.96 / 1.96, 0.5, 0.0, 0.0])
    assert np.isnan(M.harmonic_mean(np.nan, 0.5))


def test_prefix_complete():
    code = np.array([0, 0, 0, 1, 1, 1])
    frame = np.array([0, 1, 2, 0, 2, 3])
    np.testing.assert_array_equal(M.prefix_complete(code, frame, np.array([5, 5]), np.array([2, 2])), [True, False])


def test_one_blas_thread_limits_blas_inside_and_restores_it():
    from threadpoolctl import threadpool_info

    from hint_eval.scoring.bootstrap import one_blas_thread

    def blas_threads():
        return [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]

    before = blas_threads()
    with one_blas_thread():
        assert blas_threads() and set(blas_threads()) == {1}
    assert blas_threads() == before
