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

import zlib

import numpy as np

CONFIDENCE = 0.95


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
    metric is undefined (NaN); NaN where no resample defines it."""
    clean = np.where(np.isfinite(samples), samples, np.nan)
    ordered = np.sort(clean, axis=0)  # NaN sorts last
    count = np.isfinite(clean).sum(axis=0)
    alpha = (1.0 - confidence) / 2.0

    def at(q: float) -> np.ndarray:
        pos = q * np.maximum(count - 1, 0)
        low = np.floor(pos).astype(np.int64)
        high = np.minimum(low + 1, np.maximum(count - 1, 0))
        a = np.take_along_axis(ordered, low[None, ...], axis=0)[0]
        b = np.take_along_axis(ordered, high[None, ...], axis=0)[0]
        return np.where(count > 0, a + (b - a) * (pos - low), np.nan)

    if samples.shape[0] == 0:
        nan = np.full(samples.shape[1:], np.nan)
        return nan, nan
    return at(alpha), at(1.0 - alpha)
