"""Clustered bootstrap over episodes, vectorized.

Snapshots of one episode move together: a resample draws episodes with replacement, which is a
``(B, n_episodes)`` matrix of counts. Every metric here is a function of per-episode sums
(confusion cells, delays, counts), so the resampled sums are one matrix product
``counts @ per_episode_sums`` and the metric functions run on all B resamples at once.
Resamples are seeded from ``(seed, cell name)``, so a cell's intervals do not depend on which
other cells or noise levels were scored, and every noise level of a cell uses the same
resamples (paired: the accuracy drop's interval comes from the same episodes).
"""

from __future__ import annotations

import warnings
import zlib
from contextlib import AbstractContextManager

import numpy as np

CONFIDENCE = 0.95


def one_blas_thread() -> AbstractContextManager:
    """A context in which BLAS runs on one thread (threadpoolctl), restored on exit.

    The bootstrap's products are (1000 x at most a few hundred) @ (a few hundred x ~35): far too
    small for BLAS threads, which only spin and compete with the rest of the machine. On the
    shared 2-core box one thread halved the scorer's CPU time and cut its wall time 2-4x
    (docs/benchmarks.md).
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


def resample_counts(n_clusters: int, resamples: int, seed: int, cell: str) -> np.ndarray:
    """``(resamples, n_clusters)``: how often each cluster is drawn in each resample (whole numbers, float64)."""
    if resamples <= 0 or n_clusters == 0:
        return np.zeros((0, n_clusters), np.float64)
    rng = np.random.default_rng([seed, zlib.crc32(cell.encode())])
    draws = rng.integers(0, n_clusters, size=(resamples, n_clusters))
    flat = draws + (np.arange(resamples) * n_clusters)[:, None]
    counts = np.bincount(flat.ravel(), minlength=resamples * n_clusters).reshape(resamples, n_clusters)
    return counts.astype(np.float64)  # float so that ``counts @ sums`` runs in BLAS


def cluster_sums(cluster: np.ndarray, values: np.ndarray, n_clusters: int) -> np.ndarray:
    """Sum the rows of ``values`` (N, k) per cluster index: ``(n_clusters, k)``."""
    out = np.zeros((n_clusters, values.shape[1]), np.float64)
    np.add.at(out, cluster, values)
    return out


def percentile_interval(samples: np.ndarray, confidence: float = CONFIDENCE) -> tuple[np.ndarray, np.ndarray]:
    """Percentile interval over the first axis (numpy's linear interpolation), ignoring resamples where the
    metric is undefined (NaN or infinite); NaN where no resample defines it."""
    alpha = (1.0 - confidence) / 2.0
    if samples.shape[0] == 0:
        nan = np.full(samples.shape[1:], np.nan)
        return nan, nan
    finite = np.isfinite(samples)
    whole = finite.all(axis=0)  # columns without undefined resamples take numpy's vectorized quantile
    bounds = np.full((2, *samples.shape[1:]), np.nan)
    bounds[:, whole] = np.quantile(samples[:, whole], [alpha, 1.0 - alpha], axis=0)
    if not whole.all():  # np.nanquantile loops over columns, so only the ones that need it
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # "All-NaN slice": no resample defines it -> NaN
            bounds[:, ~whole] = np.nanquantile(np.where(finite, samples, np.nan)[:, ~whole], [alpha, 1.0 - alpha],
                                               axis=0)
    return bounds[0], bounds[1]
