"""Toy ground truth for the audit's commitment probe, and a recorder that commits, for a 3.0-like scripted build.

:func:`toy_truth` walks people with one shared rule until their commitment frame and with class
goals after it; ``fingerprint=True`` plants a class fingerprint before commitment (adversaries
walk 30 % slower), the thing the commitment probe exists to find. :func:`committing_recorder`
wraps a release recorder so that its episodes carry a commitment frame drawn from their seed
(:func:`commit_frame_of`), like a 3.0 world's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from generator.release.audit.truth import TruthEpisodes

ROBOT = (3.0, 2.0, np.pi / 2)


def toy_truth(n: int, frames: int = 121, seed: int = 0, fingerprint: bool = False) -> TruthEpisodes:
    """``n`` toy episodes (a third of each class) of ``frames`` frames at 10 Hz."""
    rng = np.random.default_rng(seed)
    label = np.arange(n) % 3
    commit = rng.integers(25, frames - 10, n)
    speed = rng.uniform(0.8, 1.4, n) * np.where(fingerprint & (label == 0), 0.7, 1.0)
    xy = np.zeros((n, frames, 2))
    yaw = np.zeros((n, frames))
    pos = np.column_stack([rng.uniform(1.0, 5.0, n), rng.uniform(8.0, 9.5, n)])
    heading = rng.uniform(-np.pi, np.pi, n)
    goals = np.array([[1.5, 3.5], [3.0, 2.8], [4.5, 6.0]])[label]  # after commitment the class shows at once
    for f in range(frames):
        xy[:, f], yaw[:, f] = pos, heading
        route = (np.array([3.0, 5.5]) - pos) if f < 1 else np.column_stack([np.cos(heading), np.sin(heading)])
        to = np.where((np.arange(frames)[f] >= commit)[:, None], goals - pos, route)
        want = np.arctan2(to[:, 1], to[:, 0]) + rng.normal(0, 0.2, n) * (f < commit)
        heading = heading + np.clip((want - heading + np.pi) % (2 * np.pi) - np.pi, -0.15, 0.15)
        step = np.where(f >= commit, np.where(label == 1, 0.3, 1.5), speed)
        pos = pos + 0.1 * step[:, None] * np.column_stack([np.cos(heading), np.sin(heading)])
    return TruthEpisodes(xy=xy, yaw=yaw, robot=np.tile(ROBOT, (n, 1)), commit=commit.astype(np.int64),
                         label=label.astype(np.int64))


def commit_frame_of(seeds: np.ndarray) -> np.ndarray:
    """The toy commitment frame of each episode seed: 30-69, drawn from the seed alone (the same for every class)."""
    return np.array([30 + int(np.random.default_rng([int(s), 7]).integers(40)) for s in np.asarray(seeds)], np.int32)


def committing_recorder(recorder: Any) -> Any:
    """``recorder`` whose episode batches carry :func:`commit_frame_of` their seeds."""
    def record(labels: np.ndarray, seeds: np.ndarray, config: dict[str, Any] | None = None, **kwargs: Any) -> Any:
        batch = recorder(labels, seeds, config=config, **kwargs)
        batch.commit_frame = commit_frame_of(seeds)
        return batch

    return record
