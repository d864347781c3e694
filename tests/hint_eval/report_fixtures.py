"""Synthetic leaderboard entries for the leaderboard, board and page tests, and small stand-in results.

:func:`make_entries` writes submissions on a release (the ``fake_release`` fixture) whose accuracy is
set by construction; :class:`FakeResults` and :func:`entry` make :class:`Entry` objects without any
release, for ranking tests. (The synthetic summary of the report tests is the library's
:mod:`hint_eval.report.synthetic`.)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from hint_eval.leaderboard.ranking import Entry
from hint_eval.report.data import NOISE_LEVELS


@dataclass
class FakeResults:
    """Stands in for :class:`hint_eval.scoring.results.Results`: a summary and snapshot predictions, no release."""

    summary: pd.DataFrame
    snapshot_predictions: pd.DataFrame

    def confusion(self, trigger_type, trigger_value=None, noise=0.0):
        return np.eye(3)


def entry(tmp_path: Path, name: str, results) -> Entry:
    """A leaderboard entry named ``name`` (a folder under ``tmp_path``) with ``results``."""
    folder = tmp_path / name
    folder.mkdir(exist_ok=True)
    return Entry(folder, meta={"model": name, "modality": "lidar"}, results=results)


ENTRY_ACCURACY = {"oracle": 0.97, "noisy": 0.72, "noisy-twin": 0.71, "random": None}
"""Per-frame chance of predicting the true class (None: uniform random probabilities)."""


def entry_predictions(release: Path, accuracy: float | None, seed: int, noise_levels=NOISE_LEVELS) -> pd.DataFrame:
    """A complete submission for ``release``: each frame right with chance ``accuracy`` (None: random)."""
    labels = pd.read_parquet(release / "test/labels.parquet").set_index("episode_id")["label"]
    truth = pd.read_parquet(release / "test/truth.parquet", columns=["episode_id", "frame"])
    parts = []
    for k, noise in enumerate(noise_levels):
        rng = np.random.default_rng([seed, k])
        ep = truth["episode_id"].to_numpy()
        true = labels.reindex(ep).to_numpy().astype(int)
        if accuracy is None:
            proba = rng.dirichlet(np.ones(3), size=len(ep))
        else:
            # correctness comes in runs of 10 frames, so MTCP's 5-frame runs can happen
            block = (truth["frame"].to_numpy() // 10) + 1000 * pd.factorize(ep)[0]
            ok = (rng.random(block.max() + 1) < accuracy - 0.05 * k)[block]
            wrong = (true + rng.integers(1, 3, len(ep))) % 3
            pred = np.where(ok, true, wrong)
            proba = np.full((len(ep), 3), 0.1)
            proba[np.arange(len(ep)), pred] = 0.8
        parts.append(pd.DataFrame({"episode_id": ep, "frame": truth["frame"].to_numpy(), "noise": noise,
                                   "p_adversarial": proba[:, 0], "p_collaborative": proba[:, 1],
                                   "p_neutral": proba[:, 2]}))
    return pd.concat(parts, ignore_index=True)


def make_entries(release: Path, root: Path) -> Path:
    """Write synthetic leaderboard entries for the fake release under ``root``; return ``root``.

    Four valid entries (oracle, noisy, noisy-twin, random: noisy-twin is made to be
    inseparable from noisy), one invalid (probabilities that do not sum to 1) and one whose
    meta.json names another dataset version.
    """
    from hint_eval.submission.writer import write_submission

    version = release.name.removeprefix("hint-")
    for i, (name, acc) in enumerate(ENTRY_ACCURACY.items()):
        meta = {"model": name, "modality": ["lidar", "skeleton", "both", "lidar"][i], "dataset_version": version,
                "trainable": acc is not None, "parameters": 1000 * (i + 1), "code_url": f"https://example.org/{name}",
                "hardware": "test machine",
                "latency": [{"device": "cpu", "mean_ms": 0.1 * (i + 1),
                             "measured_by": "hint-eval run" if i % 2 == 0 else "self"}]}
        seed = 1 if name == "noisy-twin" else i
        write_submission(entry_predictions(release, acc, seed), root / name / "predictions.parquet", meta=meta)
    bad = entry_predictions(release, 0.8, 7)
    bad.loc[3, "p_neutral"] = 0.9
    (root / "invalid").mkdir(parents=True)
    bad.to_csv(root / "invalid" / "predictions.csv", index=False)
    (root / "invalid" / "meta.json").write_text(
        f'{{"model": "broken", "modality": "lidar", "dataset_version": "{version}"}}')
    write_submission(entry_predictions(release, 0.9, 8), root / "other-version" / "predictions.parquet",
                     meta={"model": "elsewhere", "modality": "lidar", "dataset_version": "1.0"})
    return root
