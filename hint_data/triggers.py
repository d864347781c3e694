"""Trigger snapshots of labelled episodes by the release gate's rule, for training and model selection.

The triggers (spatial first crossings of the release's distances, 5..1 m or 5..2 m on 3.0, temporal
1..9 s) are located on the episodes' own tracked LiDAR state with the code the shortcut gate uses
(:mod:`generator.release.audit.features`, imported lazily: the generator may import nothing of
``hint_data``), so model selection on the validation split reads the validation split only, never
the test set. The spatial distances are the episodes' ``spatial_triggers`` (set by
:func:`hint_data.windows.load_split` from the release): a cell the release does not score (3.0's
1 m, which adversaries never reach) is neither selected on nor part of the approach phase. numpy
only; the baselines turn the windows into tensors themselves.
"""

from __future__ import annotations

from dataclasses import fields, replace
from typing import Any

import numpy as np

from hint_data.windows import Episodes


def gate_snapshots(episodes: Episodes) -> tuple[Any, Any]:
    """``(audit episodes, snapshots)`` of ``episodes`` by the release gate's rule, at their spatial triggers."""
    from generator.release.audit.features import AuditEpisodes, tracked_snapshots

    skeleton = episodes.skeleton if episodes.skeleton is not None else np.zeros((*episodes.present.shape, 135),
                                                                                 np.float32)
    track = episodes.track_valid if episodes.track_valid is not None else episodes.present
    audit = AuditEpisodes(episodes.lidar, track, skeleton, episodes.present, episodes.label)
    return audit, _at_spatial(tracked_snapshots(audit), episodes.spatial_triggers)


def _at_spatial(snaps: Any, spatial: tuple[int, ...] | None) -> Any:
    """``snaps`` without the spatial snapshots at distances outside ``spatial`` (None keeps them all)."""
    if spatial is None:
        return snaps
    keep = (snaps.trigger_type != "spatial") | np.isin(snaps.trigger_value, np.asarray(spatial, np.int64))
    if keep.all():
        return snaps
    return replace(snaps, **{f.name: getattr(snaps, f.name)[keep] for f in fields(snaps)})


def approach_frames(episodes: Episodes) -> np.ndarray:
    """(E, T) mask of each episode's approach phase: its frames up to its last trigger snapshot."""
    _, snaps = gate_snapshots(episodes)
    last = np.full(episodes.n_episodes, -1, np.int64)
    np.maximum.at(last, snaps.episode, snaps.frame)
    return (np.arange(episodes.n_frames)[None, :] <= last[:, None]) & episodes.present


def trigger_windows(episodes: Episodes) -> dict[str, Any]:
    """The trigger snapshot windows of labelled ``episodes`` (30 frames, numpy arrays).

    Keys ``lidar``, ``skeleton``, ``valid``, ``label``, ``cell`` (N,) names ('spatial-3', ...) and
    ``reference`` (N,) bool, the reference condition's snapshots (spatial 3 m + temporal 5 s).
    """
    from generator.release.audit.features import cut_windows
    from generator.release.audit.scoring import REFERENCE

    audit, snaps = gate_snapshots(episodes)
    w = cut_windows(audit, snaps)
    cell = snaps.cell()
    return {"lidar": w.lidar, "skeleton": w.skeleton, "valid": w.valid, "label": episodes.label[snaps.episode],
            "cell": cell, "reference": np.isin(cell, REFERENCE)}


def trigger_scores(proba: np.ndarray, windows: dict[str, Any]) -> dict[str, float]:
    """Accuracy and mean cross-entropy over all trigger snapshots, and accuracy at the reference condition."""
    label = np.asarray(windows["label"])
    hit = proba.argmax(axis=1) == label
    nll = -np.log(np.clip(proba[np.arange(len(label)), label], 1e-7, 1.0))
    ref = np.asarray(windows["reference"])
    return {"trigger_accuracy": round(float(hit.mean()), 5), "trigger_loss": round(float(nll.mean()), 5),
            "reference_accuracy": round(float(hit[ref].mean()) if ref.any() else float("nan"), 5)}
