"""The shortcut audit (docs/design.md section 11): small probes fit on the training split, scored on snapshots.

Each probe of :mod:`generator.release.audit.features` is a small gradient-boosted classifier
(scikit-learn's ``HistGradientBoostingClassifier``, fixed settings, no early stopping, so the
same data give the same figures). It is fit on the training split's trigger snapshots (cut with
the trigger rules on the episodes' tracked state) and scored on the evaluation snapshots: the
test set's (``test/triggers.parquet``) or the validation split's (same rule as training). Each
probe reports its accuracy per trigger and at the reference condition (spatial 3 m + temporal
5 s at sigma 0) with a 95 % clustered bootstrap interval over episodes.

The core lives here, in the generator, because the release build runs it as a gate before it
writes the manifest, and the generator may import none of the other packages; ``hint-data
audit`` loads a release's tables and calls the same functions (docs/design.md section 1's one lazy
``hint_data -> generator`` path, like regeneration). It needs only numpy and scikit-learn.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import sys
import zlib
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Any

import numpy as np

import schemas
from generator.errors import ReleaseError
from generator.release.audit.features import (
    PROBES,
    SHORTCUTS,
    WITHHELD,
    AuditEpisodes,
    Snapshots,
    cut_windows,
    probe_features,
)

LAYOUT = schemas.layout()
LIMITS: dict[str, float] = {"shortcut": 0.50, "ceiling": 0.92}
REFERENCE: tuple[str, ...] = tuple(f"{kind}-{value}" for kind, value in LAYOUT["reference_condition"])
RESAMPLES = 1000
CONFIDENCE = 0.95
PROBE_SETTINGS: dict[str, Any] = {"max_iter": 100, "learning_rate": 0.1, "max_leaf_nodes": 15,
                                  "min_samples_leaf": 10, "l2_regularization": 1.0, "early_stopping": False}


def _classifier(seed: int) -> Any:
    try:
        from sklearn.ensemble import HistGradientBoostingClassifier
    except ImportError:
        raise ReleaseError("the shortcut audit needs scikit-learn, which is not installed. Install it with "
                           "pip install 'hint-bench[audit]' (or pip install scikit-learn) and run again.") from None
    return HistGradientBoostingClassifier(random_state=seed, **PROBE_SETTINGS)


def _fit_predict(x_train: np.ndarray, y_train: np.ndarray, x_eval: dict[str, np.ndarray], seed: int
                 ) -> dict[str, np.ndarray]:
    """Fit one probe and predict each evaluation split's rows, on one OpenMP thread.

    One thread keeps the figures identical whatever the machine (the data card holds them, and a
    release regenerates byte for byte) and is also the fastest here: on a shared 2-core machine two
    OpenMP threads made one small fit 30 times slower (busy-waiting threads).
    """
    from threadpoolctl import threadpool_limits

    def clean(x: np.ndarray) -> np.ndarray:
        x = np.where(np.isfinite(x), x, np.nan)
        x[:, empty] = 0.0
        return x

    empty = ~np.isfinite(x_train).any(axis=0)  # a cue never seen in training (a landmark always hidden) says nothing
    model = _classifier(seed)
    with threadpool_limits(limits=1, user_api="openmp"):
        model.fit(clean(x_train), y_train)
        return {split: model.predict(clean(x)) if len(x) else np.zeros(0, y_train.dtype) for split, x in x_eval.items()}


def probe_workers(workers: int | None = None) -> int:
    """How many processes fit the probes: ``workers``, or by default the cores, at most one per probe."""
    n = workers if workers is not None else (os.cpu_count() or 1)
    return max(1, min(int(n), len(PROBES)))


def _import_sklearn() -> None:
    with contextlib.suppress(ImportError):  # _classifier says how to install it, in the job's result
        import sklearn.ensemble  # noqa: F401  (seconds: scipy.stats comes with it)


def probe_pool(workers: int | None = None) -> Executor | None:
    """A pool of :func:`probe_workers` processes for :func:`run_audits` (None for one: fits run here).

    Its processes start at once and import scikit-learn, so that created before the tables are read
    the import runs beside the reading. They are forked rather than spawned (a spawned process re-runs
    the caller's unguarded ``__main__`` script), so there is a pool only on Linux: elsewhere (macOS)
    fork is unsafe and the probes fit in the calling process, with the same figures.
    """
    n = probe_workers(workers)
    # macOS offers fork too, but a forked child of a process with system frameworks loaded can crash
    if n <= 1 or not sys.platform.startswith("linux"):
        return None
    pool = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("fork"),
                               initializer=_import_sklearn)
    pool.submit(int)  # starts every process now (a fork pool starts all of them on the first job)
    return pool


def _fit_all(jobs: list[tuple[np.ndarray, np.ndarray, dict[str, np.ndarray], int]], pool: Executor | None
             ) -> list[dict[str, np.ndarray]]:
    """:func:`_fit_predict` of every job, in ``pool`` if given (same predictions: each fit is deterministic
    on one thread)."""
    if pool is None:
        return [_fit_predict(*job) for job in jobs]
    order = sorted(range(len(jobs)), key=lambda k: -jobs[k][0].size)  # biggest fits first: the workers finish together
    out: list[dict[str, np.ndarray]] = [{} for _ in jobs]
    for k, predicted in zip(order, pool.map(_fit_predict, *zip(*(jobs[k] for k in order), strict=True)), strict=True):
        out[k] = predicted
    return out


def _interval(hits: np.ndarray, episode: np.ndarray, resamples: int, seed: int, cell: str) -> tuple[float, float]:
    """95 % percentile interval of the accuracy, resampling whole episodes (their snapshots move together).

    A local copy of the idea of ``hint_eval``'s clustered bootstrap, kept small here because the
    generator may not import ``hint_eval``.
    """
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


def _score(hits: np.ndarray, episode: np.ndarray, resamples: int, seed: int, cell: str) -> dict[str, Any]:
    if hits.size == 0:
        return {"accuracy": None, "low": None, "high": None, "n": 0}
    low, high = _interval(hits, episode, resamples, seed, cell)
    return {"accuracy": round(float(hits.mean()), 4), "low": round(low, 4), "high": round(high, 4),
            "n": int(hits.size)}


def _cells() -> list[str]:
    return [f"{kind}-{value}" for kind in ("spatial", "temporal") for value in LAYOUT["triggers"][kind]]


def run_audits(train: AuditEpisodes, train_snaps: Snapshots,
               evaluations: dict[str, tuple[AuditEpisodes, Snapshots]], *, resamples: int = RESAMPLES,
               seed: int = 0, pool: Executor | None = None) -> dict[str, dict[str, Any]]:
    """Fit every probe once on ``train_snaps`` of ``train``; score it on each evaluation split.

    ``evaluations`` maps a split name (``"val"``, ``"test"``) to its episodes and snapshots. The
    probes are independent fits: ``pool`` (:func:`probe_pool`) fits them in parallel, with the same
    figures as fitting them here one after another. Returns the ``audit.json`` document of each split.
    """
    if len(train_snaps) == 0 or len(np.unique(train.label[train_snaps.episode])) < 2:
        raise ReleaseError("the shortcut audit needs training snapshots of at least two classes; this release has "
                           f"{len(train_snaps)}. Build a release with more training episodes per class.")
    train_w = cut_windows(train, train_snaps)
    y_train = train.label[train_snaps.episode]
    cut = {split: (cut_windows(eps, snaps), snaps, eps.label[snaps.episode]) for split, (eps, snaps)
           in evaluations.items()}
    probes: dict[str, dict[str, Any]] = {split: {} for split in evaluations}
    jobs = [(probe_features(probe, train_w, train_snaps), y_train,
             {split: probe_features(probe, w, snaps) for split, (w, snaps, _) in cut.items()}, seed)
            for probe in PROBES]
    for (probe, what), predicted in zip(PROBES.items(), _fit_all(jobs, pool), strict=True):
        for split, (_, snaps, y_eval) in cut.items():
            hits = predicted[split] == y_eval
            cells = snaps.cell()
            reference = np.isin(cells, REFERENCE)
            probes[split][probe] = {
                "kind": "shortcut" if probe in SHORTCUTS else ("withheld" if probe in WITHHELD else "ceiling"),
                "features": what,
                "reference": _score(hits[reference], snaps.episode[reference], resamples, seed,
                                    f"{probe}:reference"),
                "triggers": {c: _score(hits[cells == c], snaps.episode[cells == c], resamples, seed, f"{probe}:{c}")
                             for c in _cells()},
            }
    return {split: _document(split, train_snaps, snaps, probes[split], resamples, seed)
            for split, (_, snaps) in evaluations.items()}


def run_audit(train: AuditEpisodes, train_snaps: Snapshots, evaluation: AuditEpisodes, eval_snaps: Snapshots, *,
              split: str, resamples: int = RESAMPLES, seed: int = 0) -> dict[str, Any]:
    """The ``audit.json`` document of one evaluation split (see :func:`run_audits`)."""
    return run_audits(train, train_snaps, {split: (evaluation, eval_snaps)}, resamples=resamples, seed=seed)[split]


def _document(split: str, train_snaps: Snapshots, snaps: Snapshots, probes: dict[str, Any], resamples: int,
              seed: int) -> dict[str, Any]:
    result = {
        "split": split,
        "fit_on": {"split": "train", "snapshots": len(train_snaps),
                   "episodes": len(np.unique(train_snaps.episode)),
                   "triggers": "tracked-state trigger rule"},
        "scored_on": {"split": split, "snapshots": len(snaps),
                      "episodes": len(np.unique(snaps.episode)),
                      "triggers": "test/triggers.parquet (ground truth)" if split == "test"
                      else "tracked-state trigger rule"},
        "reference_condition": list(REFERENCE),
        "chance": round(1 / len(LAYOUT["labels"]), 4),
        "limits": dict(LIMITS),
        "probe_settings": {"model": "sklearn HistGradientBoostingClassifier", **PROBE_SETTINGS, "random_state": seed},
        "bootstrap": {"resamples": resamples, "confidence": CONFIDENCE, "cluster": "episode", "seed": seed},
        "probes": probes,
    }
    result["gate"] = {"failures": gate_failures(result)}
    result["gate"]["passed"] = not result["gate"]["failures"]
    return result


def gate_failures(result: dict[str, Any]) -> list[dict[str, Any]]:
    """Every probe above its limit at the reference condition (shortcuts 50 %, the ceiling 92 %)."""
    out = []
    for probe, entry in result["probes"].items():
        if entry["kind"] not in LIMITS:
            continue  # the trigger table: only the private bundle holds it
        limit = LIMITS[entry["kind"]]
        acc = entry["reference"]["accuracy"]
        if acc is not None and acc > limit:
            out.append({"probe": probe, "accuracy": acc, "limit": limit})
    return out


def gate_message(result: dict[str, Any]) -> str:
    """One paragraph naming every failing probe and its figure (for the build's refusal)."""
    shown = "; ".join(f"{f['probe']} probe {100 * f['accuracy']:.1f} % > {100 * f['limit']:.0f} %"
                      for f in result["gate"]["failures"])
    split = "validation split" if result["split"] == "val" else f"{result['split']} split"
    return (f"the release failed its shortcut audit on the {split}'s trigger snapshots at the "
            f"reference condition ({shown}): the data let a model score without recognising intention. No manifest "
            f"was written. Change the world config (scene, sensors, behaviours) until every shortcut probe is at "
            f"most {100 * LIMITS['shortcut']:.0f} % and the ceiling at most {100 * LIMITS['ceiling']:.0f} %; "
            f"'hint-gen dataset --no-gate' builds it anyway for inspection with 'hint-data audit'.")


def _pct(entry: dict[str, Any]) -> str:
    if entry["accuracy"] is None:
        return "n/a"
    return f"{100 * entry['accuracy']:.1f} [{100 * entry['low']:.1f}, {100 * entry['high']:.1f}]"


def audit_markdown(results: dict[str, dict[str, Any]], heading: str = "##") -> str:
    """The data card's audit section: one table per evaluated split (accuracy % [95 % CI])."""
    lines = [f"{heading} Shortcut audit", "",
             "Small probes (scikit-learn HistGradientBoosting, fixed settings) fit on the training split's trigger "
             "snapshots and scored on the snapshots named below; each sees one narrow view of the window that "
             "ends at the trigger frame, so a high score names a shortcut. Accuracy in % with 95 % clustered "
             "bootstrap intervals over episodes; chance is 33.3 %. Limits: every shortcut probe at most "
             f"{100 * LIMITS['shortcut']:.0f} % and the ceiling at most {100 * LIMITS['ceiling']:.0f} % at the "
             "reference condition (spatial 3 m + temporal 5 s, sigma 0). `trigger_table` is reported, not gated: "
             "it reads future triggers, and public exports withhold the trigger table.", ""]
    for probe, what in PROBES.items():
        lines.append(f"- `{probe}`: {what}")
    for split, result in results.items():
        cells = list(next(iter(result["probes"].values()))["triggers"])
        lines += ["", f"{heading}# {'Validation' if split == 'val' else 'Test'} snapshots "
                      f"({result['scored_on']['snapshots']} snapshots of {result['scored_on']['episodes']} episodes; "
                      f"gate {'passed' if result['gate']['passed'] else 'FAILED'})", ""]
        lines.append("| probe | reference | " + " | ".join(c.replace("spatial-", "").replace("temporal-", "")
                                                         + ("m" if c.startswith("s") else "s") for c in cells) + " |")
        lines.append("|---|---|" + "---|" * len(cells))
        for probe, entry in result["probes"].items():
            row = [_pct(entry["triggers"][c]) for c in cells]
            lines.append(f"| {probe} | {_pct(entry['reference'])} | " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"
