"""Helpers shared by the submission, validation and scoring tests: synthetic predictors on a release."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hint_eval.submission.testset import TestSet, load_testset

PROBA = ["p_adversarial", "p_collaborative", "p_neutral"]


def release_facts(release: Path) -> TestSet:
    """The test-set facts of a release folder."""
    return load_testset(release)


def predictions(
    testset: TestSet, kind: str = "oracle", noise: tuple[float, ...] | None = None, frames: str = "all",
    seed: int = 0,
) -> pd.DataFrame:
    """A submission DataFrame.

    kind: oracle (always correct), wrong (always a wrong class), random (Dirichlet), or
    late:<frame> (wrong before that frame, correct from it on).
    frames: all (every frame) or triggers (the trigger frames only).
    """
    rng = np.random.default_rng(seed)
    levels = testset.noise_levels if noise is None else noise
    parts = []
    for level in levels:
        for code, (eid, n_frames) in enumerate(zip(testset.episodes, testset.frames, strict=True)):
            label = int(testset.labels[code])
            if frames == "all":
                f = np.arange(n_frames)
            else:
                f = np.unique(testset.triggers.loc[testset.triggers["code"] == code, "frame"].to_numpy())
            cls = np.full(f.size, label)
            if kind == "wrong":
                cls = (cls + 1) % 3
            elif kind.startswith("late:"):
                cls = np.where(f >= int(kind.split(":")[1]), label, (label + 1) % 3)
            if kind == "random":
                proba = rng.dirichlet([1.0, 1.0, 1.0], size=f.size)
            else:
                proba = np.full((f.size, 3), 0.1)
                proba[np.arange(f.size), cls] = 0.8
            part = pd.DataFrame({"episode_id": eid, "frame": f, "noise": level})
            part[PROBA] = proba
            parts.append(part)
    return pd.concat(parts, ignore_index=True)
