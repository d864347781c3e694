"""Trigger frames (docs/design.md section 5) and the snapshot files cut at them.

Spatial trigger at ``r`` m: the first frame whose ground-truth ``d_HR <= r`` (none if the episode
never comes that close). Temporal trigger at ``tau`` s: frame ``rate_hz * tau``. Trigger frames
come from the ground truth, so they are the same at every noise level. A release may use fewer
spatial distances than the layout's (its preset's ``spatial_triggers``): 3.0 has no 1 m trigger,
because adversaries keep 1 m from the robot by definition, so the mere existence of a 1 m snapshot
would say "not adversarial".
"""

from __future__ import annotations

import pickle
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa

import schemas

LAYOUT = schemas.layout()


@dataclass(frozen=True)
class Trigger:
    """One snapshot position."""

    snapshot_id: str
    episode: int  # row of the episode in the test arrays
    episode_id: str
    trigger_type: str
    trigger_value: int
    frame: int
    label: int


SPATIAL: tuple[int, ...] = tuple(int(r) for r in LAYOUT["triggers"]["spatial"])


def find_triggers(episode_ids: list[str], labels: np.ndarray, d_hr: np.ndarray, rate_hz: int,
                  spatial: tuple[int, ...] = SPATIAL) -> list[Trigger]:
    """Every trigger of the test episodes, in episode order, then spatial (at the distances ``spatial``)
    before temporal, by value."""
    out = []
    n_frames = d_hr.shape[1]
    for e, eid in enumerate(episode_ids):
        for r in spatial:
            hit = np.flatnonzero(d_hr[e] <= r)
            if hit.size:
                out.append(Trigger(f"{eid}-s{r}", e, eid, "spatial", int(r), int(hit[0]), int(labels[e])))
        for tau in LAYOUT["triggers"]["temporal"]:
            frame = round(tau * rate_hz)
            if frame < n_frames:
                out.append(Trigger(f"{eid}-t{tau}", e, eid, "temporal", int(tau), frame, int(labels[e])))
    return out


def trigger_table(triggers: list[Trigger], rate_hz: int) -> pa.Table:
    """``test/triggers.parquet``: snapshot_id, episode_id, trigger_type, trigger_value, frame, t, label."""
    frames = np.array([t.frame for t in triggers], np.int32)
    return pa.table({
        "snapshot_id": pa.array([t.snapshot_id for t in triggers], pa.string()),
        "episode_id": pa.array([t.episode_id for t in triggers], pa.string()),
        "trigger_type": pa.array([t.trigger_type for t in triggers], pa.string()),
        "trigger_value": pa.array(np.array([t.trigger_value for t in triggers], np.int32)),
        "frame": pa.array(frames),
        "t": pa.array(frames / float(rate_hz)),
        "label": pa.array(np.array([t.label for t in triggers], np.int8)),
    })


def snapshot_bytes(trig: Trigger, lidar: np.ndarray, skeleton: np.ndarray, noise: float, version: str,
                   rate_hz: int) -> bytes:
    """The pickled snapshot dict for ``trig`` from one episode's (T, 9) LiDAR and (T, 135) skeleton arrays.

    The window of ``LAYOUT['window']`` frames ends at the trigger frame; frames before the episode
    start are zero with ``valid = False``.
    """
    window = LAYOUT["window"]
    f = trig.frame
    lo = max(0, f - window + 1)
    pad = window - (f - lo + 1)
    lid = np.zeros((window, lidar.shape[1]), np.float32)
    ske = np.zeros((window, skeleton.shape[1]), np.float32)
    valid = np.zeros(window, bool)
    lid[pad:], ske[pad:], valid[pad:] = lidar[lo: f + 1], skeleton[lo: f + 1], True
    snap: dict[str, Any] = {
        "snapshot_id": trig.snapshot_id, "episode_id": trig.episode_id, "trigger_type": trig.trigger_type,
        "trigger_value": trig.trigger_value, "frame": f, "t": f / float(rate_hz), "noise": float(noise),
        "version": version, "label": trig.label, "label_name": LAYOUT["labels"][trig.label],
        "lidar": lid, "skeleton": ske, "valid": valid,
    }
    return pickle.dumps(snap, protocol=5)
