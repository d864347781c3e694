"""A synthetic long-form summary (docs/design.md section 7) for report tests, and checks of it.

``synthetic_summary`` writes rows in the exact format of ``hint-eval score``: reference rows
with an empty trigger_value, latency rows with trigger_type ``all`` and a device. Some cells
are left out on purpose (fusion has no MTCP at 1 m, lstm no GPU latency and no sigma 0.1) so
tests can check that missing numbers show as ``n/a`` with a footnote.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from hint_eval.report.data import NOISE_LEVELS, SPATIAL, SUMMARY_COLUMNS, TEMPORAL

MODELS = {"geo": 0.58, "lstm": 0.745, "fusion": 0.894}


def _row(model, ttype, tval, noise, metric, value, half=None, n=300, device=""):
    low, high = (value - half, value + half) if half is not None else (np.nan, np.nan)
    return {"model": model, "trigger_type": ttype, "trigger_value": tval, "noise": noise, "device": device,
            "metric": metric, "value": value, "ci_low": low, "ci_high": high, "n": n}


def synthetic_rows() -> list[dict]:
    """Rows for geo, lstm and fusion with a few cells deliberately missing."""
    rows = []
    for k, (model, acc) in enumerate(MODELS.items()):
        noises = NOISE_LEVELS if model != "lstm" else NOISE_LEVELS[:2]
        for noise in noises:
            a = acc - 0.4 * noise * (3 - k)
            for metric, offset in (("accuracy", 0.0), ("precision", 0.01), ("recall", -0.01), ("f1", 0.0)):
                rows.append(_row(model, "reference", np.nan, noise, metric, a + offset, 0.03, 600))
            rows.append(_row(model, "reference", np.nan, noise, "accuracy_drop", acc - a, 0.02, 600))
            for r in SPATIAL:
                rows.append(_row(model, "spatial", r, noise, "accuracy", a - 0.02 * r, 0.05))
                if not (model == "fusion" and r == 1):
                    rows.append(_row(model, "spatial", r, noise, "mtcp", 6 - 4 * acc + 0.3 * r, 0.2))
            for tau in TEMPORAL:
                rows.append(_row(model, "temporal", tau, noise, "accuracy", a - 0.1 + 0.02 * tau, 0.05))
                rows.append(_row(model, "temporal", tau, noise, "mtcp", 7 - 4 * acc - 0.2 * tau, 0.2))
        for stat, f in (("latency_ms_mean", 1.0), ("latency_ms_p50", 0.9), ("latency_ms_p95", 1.5)):
            rows.append(_row(model, "all", np.nan, np.nan, stat, f * (0.01 + k * 0.9), None, 2000, "cpu"))
            if model != "lstm":
                rows.append(_row(model, "all", np.nan, np.nan, stat, f * (0.005 + k * 0.1), None, 2000, "gpu"))
    return rows


def synthetic_summary(path: Path) -> Path:
    """Write the synthetic summary CSV to ``path`` and return it."""
    pd.DataFrame(synthetic_rows(), columns=list(SUMMARY_COLUMNS)).to_csv(path, index=False)
    return path



# ---- synthetic leaderboard entries on the fake release ------------------------------------------------------------
ENTRY_ACCURACY = {"oracle": 0.97, "noisy": 0.72, "noisy-twin": 0.71, "random": None}
"""Per-frame chance of predicting the true class (None: uniform random probabilities)."""


def _predictions(release: Path, accuracy: float | None, seed: int, noise_levels=NOISE_LEVELS) -> pd.DataFrame:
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
        write_submission(_predictions(release, acc, seed), root / name / "predictions.parquet", meta=meta)
    bad = _predictions(release, 0.8, 7)
    bad.loc[3, "p_neutral"] = 0.9
    (root / "invalid").mkdir(parents=True)
    bad.to_csv(root / "invalid" / "predictions.csv", index=False)
    (root / "invalid" / "meta.json").write_text(
        f'{{"model": "broken", "modality": "lidar", "dataset_version": "{version}"}}')
    write_submission(_predictions(release, 0.9, 8), root / "other-version" / "predictions.parquet",
                     meta={"model": "elsewhere", "modality": "lidar", "dataset_version": "1.0"})
    return root
