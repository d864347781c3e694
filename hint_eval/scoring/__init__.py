"""Scoring: per-episode metrics, cluster bootstrap intervals, the scorer and its results.

The public names below are imported on first use (:func:`schemas.kit.lazy.lazy_exports`).
``hint_eval.scoring.score`` is the module; the public scoring function is ``hint_eval.score``.
"""

from __future__ import annotations

from schemas.kit.lazy import lazy_exports

_LAZY: dict[str, str] = {
    "score_report": "hint_eval.scoring.score:score_report",
    "Results": "hint_eval.scoring.results:Results",
    "toolkit_version": "hint_eval.scoring.results:toolkit_version",
    "confusion": "hint_eval.scoring.metrics:confusion",
    "classification": "hint_eval.scoring.metrics:classification",
    "time_to_correct": "hint_eval.scoring.metrics:time_to_correct",
    "flip_rate": "hint_eval.scoring.metrics:flip_rate",
    "brier": "hint_eval.scoring.metrics:brier",
    "log_loss": "hint_eval.scoring.metrics:log_loss",
    "accuracy_auc": "hint_eval.scoring.metrics:accuracy_auc",
    "stable_wrong": "hint_eval.scoring.metrics:stable_wrong",
    "ece": "hint_eval.scoring.metrics:ece",
    "reliability": "hint_eval.scoring.metrics:reliability",
    "commitment": "hint_eval.scoring.metrics:commitment",
    "harmonic_mean": "hint_eval.scoring.metrics:harmonic_mean",
    "normalized_area": "hint_eval.scoring.metrics:normalized_area",
    "decision_cost": "hint_eval.scoring.metrics:decision_cost",
    "cost_area": "hint_eval.scoring.metrics:cost_area",
    "hard_correct": "hint_eval.scoring.metrics:hard_correct",
    "SLICES": "hint_eval.scoring.slices:SLICES",
    "slice_levels": "hint_eval.scoring.slices:slice_levels",
    "resample_counts": "hint_eval.scoring.bootstrap:resample_counts",
    "cluster_sums": "hint_eval.scoring.bootstrap:cluster_sums",
    "percentile_interval": "hint_eval.scoring.bootstrap:percentile_interval",
}

__all__ = sorted(_LAZY)
__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
