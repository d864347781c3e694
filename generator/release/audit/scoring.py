"""The audit's figures: accuracy per trigger cell and at the reference condition, with episode-bootstrap intervals.

A local copy of the idea of ``hint_eval``'s clustered bootstrap, kept small here because the
generator may not import ``hint_eval``: whole episodes are resampled (their snapshots move
together), 1,000 times by default, and the 95 % percentile interval is reported. Every probe is
scored through :func:`score_cells`, the fitted ones on their hits (0 or 1), the latent ceiling on
each snapshot's probability of being classified right.
"""

from __future__ import annotations

import zlib
from typing import Any

import numpy as np

import schemas
from generator.release.audit.features import Snapshots
from generator.release.audit.profile import legacy_name

LAYOUT = schemas.layout()
REFERENCE: tuple[str, ...] = tuple(f"{kind}-{value}" for kind, value in LAYOUT["reference_condition"])
RESAMPLES = 1000
CONFIDENCE = 0.95


def interval(hits: np.ndarray, episode: np.ndarray, resamples: int, seed: int, cell: str) -> tuple[float, float]:
    """95 % percentile interval of the mean of ``hits``, resampling whole episodes; seeded by ``seed`` and ``cell``."""
    _, cluster = np.unique(episode, return_inverse=True)
    n_clusters = int(cluster.max()) + 1 if cluster.size else 0
    if resamples <= 0 or n_clusters == 0:
        return float("nan"), float("nan")
    per_hits = np.bincount(cluster, weights=hits.astype(np.float64), minlength=n_clusters)
    per_n = np.bincount(cluster, minlength=n_clusters).astype(np.float64)
    rng = np.random.default_rng([seed, zlib.crc32(cell.encode())])
    draws = rng.integers(0, n_clusters, size=(resamples, n_clusters))
    flat = (draws + (np.arange(resamples) * n_clusters)[:, None]).ravel()
    counts = np.bincount(flat, minlength=resamples * n_clusters).reshape(resamples, n_clusters).astype(np.float64)
    acc = (counts @ per_hits) / np.maximum(counts @ per_n, 1.0)
    alpha = (1.0 - CONFIDENCE) / 2.0
    low, high = np.quantile(acc, [alpha, 1.0 - alpha])
    return float(low), float(high)


def score(hits: np.ndarray, episode: np.ndarray, resamples: int, seed: int, cell: str) -> dict[str, Any]:
    """``{accuracy, low, high, n}`` of ``hits`` (None figures for an empty cell)."""
    if hits.size == 0:
        return empty_score()
    low, high = interval(hits, episode, resamples, seed, cell)
    return {"accuracy": round(float(hits.mean()), 4), "low": round(low, 4), "high": round(high, 4),
            "n": int(hits.size)}


def empty_score() -> dict[str, Any]:
    """The figure of a cell without snapshots."""
    return {"accuracy": None, "low": None, "high": None, "n": 0}


def score_cells(probe: str, hits: np.ndarray, snaps: Snapshots, cells: list[str], resamples: int, seed: int,
                keep: np.ndarray | None = None) -> dict[str, Any]:
    """The ``reference`` and per-trigger figures of ``hits`` (N,) over ``snaps``, restricted to ``keep`` (N,).

    The bootstrap of each cell is seeded by the probe's pre-3.0 name (``summary`` draws as 2.0's
    ``ceiling`` did), so 2.0's figures are the same under the new names.
    """
    name = legacy_name(probe)
    keep = np.ones(len(snaps), bool) if keep is None else keep
    names = snaps.cell()
    reference = np.isin(names, REFERENCE) & keep
    return {"reference": score(hits[reference], snaps.episode[reference], resamples, seed, f"{name}:reference"),
            "triggers": {c: score(hits[(names == c) & keep], snaps.episode[(names == c) & keep], resamples, seed,
                                  f"{name}:{c}") for c in cells}}
