"""The latent ceiling's exact computation against Monte-Carlo draws of the same cue model (toys, no release)."""

from __future__ import annotations

import numpy as np
import pytest

from generator.release.audit.ceiling import (
    glance_accuracy,
    known_probability,
    latent_correctness,
    negative_binomial_pmf,
    onset_count_pmf,
)
from generator.release.audit.profile import GlanceModel, LeadModel

GLANCES = GlanceModel(shape=3.0, means=(0.15, 0.8, 0.3), rate_hz=10)
LEAD = LeadModel(median_s=0.8, log_sigma=0.4, min_s=0.2, max_s=1.5)
DRAWS = 400_000


def _draw_counts(rng, frames, n, glances=GLANCES):
    """(labels, onset counts) of ``n`` people drawn as the sensors draw them: a Gamma rate, one Bernoulli per frame."""
    labels = rng.integers(0, 3, n)
    rate = rng.gamma(glances.shape, 1.0, n) * np.asarray(glances.means)[labels] / glances.shape
    return labels, rng.binomial(frames, -np.expm1(-rate / glances.rate_hz))


@pytest.mark.parametrize("frames", [10, 51])
def test_the_onset_count_distribution_matches_simulated_people(frames):
    rng = np.random.default_rng(frames)
    for label, mean in enumerate(GLANCES.means):
        _, counts = _draw_counts(rng, frames, DRAWS, GlanceModel(3.0, (mean,) * 3, 10))
        observed = np.bincount(counts, minlength=frames + 1) / DRAWS
        exact = onset_count_pmf(frames, mean, 3.0, 10)
        assert exact.sum() == pytest.approx(1.0, abs=1e-9)
        assert np.abs(observed - exact).max() < 0.003, label  # the draws' own noise is about 0.001


def test_no_onset_has_the_closed_form_of_the_gamma_mixture():
    # P(n = 0) = E[exp(-rate F / r)] = (1 + theta F / r) ** -k exactly
    for frames in (1, 30, 120):
        theta = 0.8 / 3.0
        assert onset_count_pmf(frames, 0.8, 3.0, 10)[0] == pytest.approx((1 + theta * frames / 10) ** -3, rel=1e-9)


def test_the_negative_binomial_is_the_count_of_a_poisson_process_at_a_gamma_rate():
    rng = np.random.default_rng(5)
    rate = rng.gamma(3.0, 0.8 / 3.0, DRAWS)
    counts = rng.poisson(rate * 5.0)
    observed = np.bincount(counts, minlength=30)[:30] / DRAWS
    assert np.abs(observed - negative_binomial_pmf(29, 5.0, 0.8, 3.0)).max() < 0.003
    # and the per-frame process tends to it as the frames get short
    fine = onset_count_pmf(5000, 0.8, 3.0, 1000)[:30]
    assert np.abs(fine - negative_binomial_pmf(29, 5.0, 0.8, 3.0)).max() < 1e-3


@pytest.mark.parametrize("frames", [10, 31, 91])
def test_the_exact_bayes_accuracy_is_what_the_posterior_classifier_scores_on_simulated_counts(frames):
    rng = np.random.default_rng(frames)
    labels, counts = _draw_counts(rng, frames, DRAWS)
    likelihood = np.stack([onset_count_pmf(frames, m, 3.0, 10) for m in GLANCES.means])
    predicted = likelihood[:, counts].argmax(axis=0)
    assert (predicted == labels).mean() == pytest.approx(glance_accuracy(frames, GLANCES), abs=0.003)
    # informative, far from saturated, and growing with the exposure
    assert 0.4 < glance_accuracy(frames, GLANCES) < 0.7


def test_without_glances_there_is_nothing_before_commitment():
    assert glance_accuracy(50, None) == pytest.approx(1 / 3)
    assert glance_accuracy(50, GlanceModel(3.0, (0.3, 0.3, 0.3), 10)) == pytest.approx(1 / 3)


def test_the_head_reveals_the_goal_with_the_probability_of_its_drawn_lead():
    rng = np.random.default_rng(2)
    leads = np.clip(LEAD.median_s * np.exp(LEAD.log_sigma * rng.standard_normal(DRAWS)), LEAD.min_s, LEAD.max_s)
    lead_frames = np.rint(leads * 10).astype(int)
    d = np.arange(-2, 18)
    simulated = np.array([(lead_frames >= k).mean() if k > 0 else 1.0 for k in d])
    assert np.abs(known_probability(d, LEAD, 10) - simulated).max() < 0.003
    assert known_probability(np.array([16]), LEAD, 10)[0] == 0.0  # beyond the longest lead: not yet
    np.testing.assert_array_equal(known_probability(d, None, 10), (d <= 0).astype(float))


def test_a_snapshot_is_right_for_sure_after_commitment_and_at_the_glance_accuracy_long_before():
    frame = np.array([9, 9, 30, 50])
    commit = np.array([60, 9, 25, 55])
    q = latent_correctness(frame, commit, GLANCES, LEAD, 10)
    assert q[0] == pytest.approx(glance_accuracy(10, GLANCES))  # 5 s before commitment: glances only
    assert q[1] == 1.0 and q[2] == 1.0  # at and after commitment the goal gives the class
    lead_known = known_probability(np.array([5]), LEAD, 10)[0]
    assert 0 < lead_known < 1
    assert q[3] == pytest.approx(lead_known + (1 - lead_known) * glance_accuracy(51, GLANCES))
