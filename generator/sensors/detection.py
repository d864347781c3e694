"""Person detection from a scan: background subtraction, clustering, leg pairing.

The room is static and the robot stationary, so a beam whose return is shorter than the wall
range by more than ``background_margin`` hit something new: a leg. Consecutive foreground beams
closer than ``cluster_gap`` form a cluster; clusters wider than ``max_cluster_width`` are not
legs. Two leg clusters closer than ``leg_pair_distance`` are one person, detected at their
midpoint; a leg without a partner (the other one occluded or merged into it) is a person
detected at that leg. Everything is vectorized over all frames of all episodes at once.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from generator.sensors.lidar import LidarGeometry, ScanWindows

MAX_CLUSTERS = 4  # leg clusters kept per frame (one person has at most two; the rest is margin)
_PAIRS = tuple(itertools.combinations(range(MAX_CLUSTERS), 2))
MAX_DETECTIONS = len(_PAIRS) + MAX_CLUSTERS
SINGLE_FROM = len(_PAIRS)  # detection slots from here on hold lone legs, before it leg pairs


def slot_std(single_leg_std: float) -> np.ndarray:
    """(D,) extra measurement std of each detection slot: ``single_leg_std`` for the lone-leg slots."""
    out = np.zeros(MAX_DETECTIONS)
    out[SINGLE_FROM:] = single_leg_std
    return out


def detect_people(geometry: LidarGeometry, scan: ScanWindows) -> np.ndarray:
    """(E, T, D, 2) person detections (lab frame, m) per frame; missing slots are NaN."""
    cfg = geometry.cfg
    e, t, k = scan.index.shape
    frames = e * t
    index = scan.index.reshape(frames, k)
    ranges = scan.ranges.reshape(frames, k)
    safe = np.clip(index, 0, geometry.n_beams - 1)
    episode = geometry.rows(e)[np.arange(frames) // t]  # each frame row's laser pose
    row = episode[:, None]
    fg = scan.valid.reshape(frames, k) & np.isfinite(ranges) & (ranges < geometry.wall_range[row, safe] - cfg[
        "background_margin"])
    rr = np.where(fg, ranges, 0.0)
    origin = geometry.origin[episode]
    px = origin[:, 0:1] + rr * geometry.cos[row, safe]
    py = origin[:, 1:2] + rr * geometry.sin[row, safe]

    # A foreground beam starts a new cluster unless the previous beam is its neighbour, also
    # foreground, and close enough.
    joined = np.zeros_like(fg)
    step = np.hypot(px[:, 1:] - px[:, :-1], py[:, 1:] - py[:, :-1])
    joined[:, 1:] = fg[:, 1:] & fg[:, :-1] & (index[:, 1:] - index[:, :-1] == 1) & (step < cfg["cluster_gap"])
    starts_mask = fg & ~joined
    flat_fg = np.flatnonzero(fg.ravel())
    out = np.full((frames, MAX_DETECTIONS, 2), np.nan)
    if flat_fg.size == 0:
        return out.reshape(e, t, MAX_DETECTIONS, 2)
    cid = np.cumsum(starts_mask.ravel())[flat_fg] - 1  # cluster id of every foreground point, sorted
    n_clusters = int(cid[-1]) + 1
    ones = np.ones_like(cid, dtype=np.float64)
    count = np.bincount(cid, ones, n_clusters)
    cx = np.bincount(cid, px.ravel()[flat_fg], n_clusters) / count
    cy = np.bincount(cid, py.ravel()[flat_fg], n_clusters) / count
    first = np.searchsorted(cid, np.arange(n_clusters), side="left")
    last = np.searchsorted(cid, np.arange(n_clusters), side="right") - 1
    fx, fy = px.ravel()[flat_fg], py.ravel()[flat_fg]
    width = np.hypot(fx[last] - fx[first], fy[last] - fy[first])
    frame = flat_fg[first] // k
    # The visible arc of a circle lies on its near side: its centroid is about r * pi / 4 from the centre.
    bx, by = cx - origin[frame, 0], cy - origin[frame, 1]
    norm = np.maximum(np.hypot(bx, by), 1e-9)
    push = cfg["leg_radius"] * math.pi / 4
    cx, cy = cx + push * bx / norm, cy + push * by / norm

    keep = width <= cfg["max_cluster_width"]
    frame, cx, cy = frame[keep], cx[keep], cy[keep]
    rank = np.arange(frame.size) - np.searchsorted(frame, frame, side="left")
    keep = rank < MAX_CLUSTERS
    legs = np.full((frames, MAX_CLUSTERS, 2), np.nan)
    legs[frame[keep], rank[keep]] = np.stack([cx[keep], cy[keep]], axis=-1)

    a = legs[:, [i for i, _ in _PAIRS]]
    b = legs[:, [j for _, j in _PAIRS]]
    paired = np.linalg.norm(a - b, axis=-1) < cfg["leg_pair_distance"]  # NaN compares False
    out[:, : len(_PAIRS)] = np.where(paired[..., None], (a + b) / 2, np.nan)
    in_pair = np.zeros((frames, MAX_CLUSTERS), bool)
    for p, (i, j) in enumerate(_PAIRS):
        in_pair[:, i] |= paired[:, p]
        in_pair[:, j] |= paired[:, p]
    out[:, len(_PAIRS):] = np.where(in_pair[..., None], np.nan, legs)
    return out.reshape(e, t, MAX_DETECTIONS, 2)
