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


def relabel_hidden(release: Path, out: Path) -> Path:
    """A copy of ``release`` at ``out`` whose public part is byte-identical and whose hidden part differs.

    Labels are rotated, the trigger table gets other frames and labels (and loses its spatial
    1 m rows), the truth other distances and phases, and the snapshots are gone; the test inputs,
    data card and manifest stay as they are. Two such releases have the same public export, so
    whatever a public-only check reports must be the same for both.
    """
    import shutil

    shutil.copytree(release, out)
    for snapshots in out.glob("test/noise-*/triggers"):
        shutil.rmtree(snapshots)
    labels = pd.read_parquet(out / "test/labels.parquet")
    labels["label"] = ((labels["label"] + 1) % 3).astype(np.int8)
    labels.to_parquet(out / "test/labels.parquet", index=False)
    triggers = pd.read_parquet(out / "test/triggers.parquet")
    triggers = triggers[~((triggers["trigger_type"] == "spatial") & (triggers["trigger_value"] == 1))].copy()
    spatial = triggers["trigger_type"] == "spatial"
    frames = pd.read_parquet(out / "test/truth.parquet", columns=["episode_id", "frame"])
    last = frames.groupby("episode_id")["frame"].max()
    moved = np.minimum(triggers["frame"] + 7, triggers["episode_id"].map(last).to_numpy())
    triggers["frame"] = np.where(spatial, moved, triggers["frame"]).astype(triggers["frame"].dtype)
    triggers["t"] = triggers["frame"] / 10.0
    triggers["label"] = ((triggers["label"] + 1) % 3).astype(np.int8)
    triggers.to_parquet(out / "test/triggers.parquet", index=False)
    truth = pd.read_parquet(out / "test/truth.parquet")
    truth["d_HR"] = truth["d_HR"] + 1.0
    truth["phase"] = "other"
    truth.to_parquet(out / "test/truth.parquet", index=False)
    return out
