"""The latent ceiling: how well a classifier that knows the simulator's latent variables can do, computed exactly.

docs/design.md section 13. In a world with one controller and a commitment time (3.0) the class
enters a snapshot's data only through what the episode draws:

* **after commitment** the person heads for the class goal, so a classifier that knows the latent
  target knows the class. The anticipatory head shows the new target a lead ``L`` before the body
  acts on it (lognormal, clipped, :class:`~generator.release.audit.profile.LeadModel`); the body
  acts at the commitment frame ``c`` or later (a person pausing there acts when the pause ends), so
  taking ``c`` as that moment can only reveal the class earlier: at a snapshot ``d = c - f`` frames
  before commitment the class is known with probability ``P(rint(L * rate) >= d)``.
* **before that** the only class evidence is the glances at the robot: a person's rate ``lambda`` is
  Gamma(shape ``k``, mean ``m_c``) and each frame holds an onset with probability
  ``1 - exp(-lambda / rate)``, from spawn on (:class:`~generator.release.audit.profile.GlanceModel`).
  Given ``lambda`` the onsets of ``F`` frames are independent Bernoulli draws, so their count ``n``
  is a sufficient statistic, with the class marginal ``P(n | F, c) = E[Binomial(n; F, p(lambda))]``
  (a Gamma mixture, computed by Gauss-Laguerre quadrature; in continuous time it is the negative
  binomial of :func:`negative_binomial_pmf`). The Bayes classifier picks the class of highest
  posterior, and its accuracy at ``F`` frames is exactly ``sum_n max_c pi_c P(n | F, c)`` with the
  simulator's class prior ``pi`` (balanced: 1/3 each; the shared route makes reaching a spatial
  trigger before commitment the same for every class).

So a snapshot at frame ``f`` is classified right with probability
``q = P_known + (1 - P_known) * A(f + 1)``, and the latent ceiling of a trigger cell is the mean of
``q`` over its snapshots, with the episode bootstrap of every audit figure. Nothing here is fitted:
every step is exact under the cue model, and where the model gives the class away (after
commitment) it is counted as known, so the figure is an upper bound on what any model of the
released sensors can reach on average. A world without a glance model has no class evidence
before commitment (``A = 1/3``); a world without the anticipatory head reveals the class at the
commitment frame.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from generator.release.audit.profile import GlanceModel, LeadModel

QUADRATURE_NODES = 160


@lru_cache(maxsize=8)
def _laguerre(alpha: float, nodes: int) -> tuple[np.ndarray, np.ndarray]:
    from scipy.special import gammaln, roots_genlaguerre

    x, w = roots_genlaguerre(nodes, alpha)
    return x, w / np.exp(gammaln(alpha + 1.0))  # weights of the Gamma(alpha + 1, 1) density


def onset_count_pmf(frames: int, mean: float, shape: float, rate_hz: int, nodes: int = QUADRATURE_NODES
                    ) -> np.ndarray:
    """(frames + 1,) probability of ``n`` onset frames among ``frames`` frames for a person of one class.

    The person's rate is Gamma(``shape``, ``mean / shape``); given it, each frame holds an onset with
    probability ``1 - exp(-rate / rate_hz)``.
    """
    from scipy.stats import binom

    n = np.arange(frames + 1)
    if mean <= 0.0:
        return (n == 0).astype(np.float64)
    x, w = _laguerre(float(shape) - 1.0, nodes)
    p = -np.expm1(-(mean / shape) * x / rate_hz)  # (nodes,)
    pmf = binom.pmf(n[:, None], frames, p[None, :]) @ w
    return pmf / pmf.sum()  # the quadrature's last digits


def negative_binomial_pmf(n_max: int, seconds: float, mean: float, shape: float) -> np.ndarray:
    """(n_max + 1,) the continuous-time limit: onsets a Poisson process at a Gamma(shape, mean / shape) rate
    over ``seconds``, whose count is negative binomial with ``shape`` and ``p = theta T / (1 + theta T)``."""
    from scipy.stats import nbinom

    theta = mean / shape
    return nbinom.pmf(np.arange(n_max + 1), shape, 1.0 / (1.0 + theta * seconds))


def glance_accuracy(frames: int, glances: GlanceModel | None, prior: np.ndarray | None = None) -> float:
    """Accuracy of the Bayes classifier that sees the glance onsets of the first ``frames`` frames: ``sum_n max_c
    pi_c P(n | c)``; ``prior`` (3,) the class prior, balanced by default. Without a glance model: ``max pi``."""
    pi = np.full(3, 1 / 3) if prior is None else np.asarray(prior, np.float64)
    if glances is None or frames <= 0:
        return float(pi.max())
    joint = np.stack([pi[c] * onset_count_pmf(frames, glances.means[c], glances.shape, glances.rate_hz)
                      for c in range(len(pi))])
    return float(joint.max(axis=0).sum())


@lru_cache(maxsize=4096)
def _balanced_accuracy(frames: int, glances: GlanceModel | None) -> float:
    return glance_accuracy(frames, glances)  # the validation and the test split share most exposures


def known_probability(frames_to_commit: np.ndarray, lead: LeadModel | None, rate_hz: int) -> np.ndarray:
    """(N,) probability that the class is known ``frames_to_commit`` frames before the commitment frame.

    At or after commitment (``<= 0``) it is 1; before it, the head has turned to the class goal when the
    lead in frames, ``rint(L * rate_hz)``, reaches the distance (a lognormal lead clipped to its range).
    """
    from scipy.stats import norm

    d = np.asarray(frames_to_commit, np.float64)
    out = (d <= 0).astype(np.float64)
    if lead is None:
        return out
    seconds = (d - 0.5) / rate_hz  # rint(L * rate) >= d  <=>  L >= (d - 0.5) / rate
    with np.errstate(divide="ignore", invalid="ignore"):
        tail = norm.sf(np.log(np.maximum(seconds, 1e-12) / lead.median_s) / lead.log_sigma)
    before = np.where(seconds <= lead.min_s, 1.0, np.where(seconds > lead.max_s, 0.0, tail))
    return np.where(d <= 0, 1.0, before)


def latent_correctness(frame: np.ndarray, commit_frame: np.ndarray, glances: GlanceModel | None,
                       lead: LeadModel | None, rate_hz: int) -> np.ndarray:
    """(N,) each snapshot's probability of being classified right by the latent classifier (module docstring):
    ``frame`` (N,) its trigger frame, ``commit_frame`` (N,) its episode's commitment frame."""
    frame = np.asarray(frame, np.int64)
    known = known_probability(np.asarray(commit_frame, np.int64) - frame, lead, rate_hz)
    accuracy = {int(f): _balanced_accuracy(int(f) + 1, glances) for f in np.unique(frame[known < 1.0])}
    glance = np.array([accuracy.get(int(f), 1.0) for f in frame], np.float64)
    return known + (1.0 - known) * glance
