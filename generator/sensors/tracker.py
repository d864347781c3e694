"""A constant-velocity Kalman tracker with gating (the role SPENCER plays in the paper).

One track per episode, all episodes of a batch stepped together (a loop over frames only).
State ``[x, y, vx, vy]``; each frame the detection nearest in Mahalanobis distance inside the
gate updates the track; a track without a detection coasts on its prediction and is lost after
``max_misses`` frames; a new track needs ``confirm_hits`` detections before it is reported.
The heading comes from the velocity direction through an alpha-beta filter (held while the
person is slower than ``yaw_min_speed``), which also gives the yaw rate.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Track:
    """Tracker output for ``E`` episodes of ``T`` frames.

    Attributes:
        state: (E, T, 6) ``x_H, y_H, yaw_H, vx_H, vy_H, wz_H``; zeros where ``valid`` is False.
        valid: (E, T) bool, the track is confirmed and has had a detection within ``valid_misses`` frames.
    """

    state: np.ndarray
    valid: np.ndarray


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


def track_people(detections: np.ndarray, config: dict[str, Any], rate_hz: int,
                 extra_std: float | np.ndarray = 0.0, slot_std: np.ndarray | None = None) -> Track:
    """Track the person through ``detections`` (E, T, D, 2; NaN = no detection).

    ``extra_std`` (scalar or (E,)) is the noise level's sigma added to the detections: the
    filter's measurement noise grows with it so that the gate stays calibrated. Episodes are
    independent, so several noise levels can be tracked in one call by stacking them along E.
    ``slot_std`` (D,) adds a measurement std per detection slot (a lone leg is a less precise
    detection of the person than the midpoint of two legs).
    """
    cfg = config["sensors"]["tracker"]
    e, t, d, _ = detections.shape
    dt = 1.0 / rate_hz
    f = np.eye(4)
    f[0, 2] = f[1, 3] = dt
    q1 = cfg["accel_std"] ** 2 * np.array([[dt**4 / 4, dt**3 / 2], [dt**3 / 2, dt**2]])
    q = np.zeros((4, 4))
    q[np.ix_([0, 2], [0, 2])] = q1
    q[np.ix_([1, 3], [1, 3])] = q1
    r_var = cfg["measurement_std"] ** 2 + np.broadcast_to(np.asarray(extra_std, float) ** 2, (e,))
    slot_var = np.zeros(d) if slot_std is None else np.asarray(slot_std, float) ** 2
    x = np.zeros((e, 4))
    p = np.tile(np.eye(4), (e, 1, 1))
    active = np.zeros(e, bool)
    hits = np.zeros(e, np.int64)
    misses = np.zeros(e, np.int64)
    yaw = np.zeros(e)
    wz = np.zeros(e)
    yaw_init = np.zeros(e, bool)
    out = np.zeros((e, t, 6))
    valid = np.zeros((e, t), bool)
    rows = np.arange(e)
    for i in range(t):
        z = detections[:, i]  # (E, D, 2)
        present = ~np.isnan(z[..., 0])
        # predict
        x = x @ f.T
        p = f @ p @ f.T + q
        r_d = r_var[:, None] + slot_var[None, :]  # (E, D)
        s00d, s11d = p[:, 0, 0, None] + r_d, p[:, 1, 1, None] + r_d
        s01 = p[:, 0, 1]
        det_d = s00d * s11d - s01[:, None] ** 2
        nu = z - x[:, None, :2]
        m2 = (s11d * nu[..., 0] ** 2 - 2 * s01[:, None] * nu[..., 0] * nu[..., 1] + s00d * nu[..., 1] ** 2) / det_d
        m2 = np.where(present, m2, np.inf)
        best = np.argmin(m2, axis=1)
        best_m2 = m2[rows, best]
        gated = active & (best_m2 <= cfg["gate_chi2"])
        # update the gated tracks with the measurement noise of the chosen slot
        zb = z[rows, best]
        s00, s11, det = s00d[rows, best], s11d[rows, best], det_d[rows, best]
        s_inv = np.stack([np.stack([s11, -s01], -1), np.stack([-s01, s00], -1)], -2) / det[:, None, None]
        k_gain = p[:, :, :2] @ s_inv  # (E, 4, 2)
        innov = np.where(gated[:, None], zb - x[:, :2], 0.0)
        x = x + np.einsum("eij,ej->ei", k_gain, innov)
        p_upd = p - k_gain @ p[:, :2, :]
        p = np.where(gated[:, None, None], p_upd, p)
        hits = np.where(gated, hits + 1, hits)
        misses = np.where(active & ~gated, misses + 1, np.where(gated, 0, misses))
        lost = active & (misses > cfg["max_misses"])
        active = active & ~lost
        # start a track at the first detection where there is none
        start = ~active & present.any(axis=1)
        first = np.argmax(present, axis=1)
        z0 = z[rows, first]
        x = np.where(start[:, None], np.concatenate([np.nan_to_num(z0), np.zeros((e, 2))], axis=1), x)
        p0 = np.zeros((e, 4, 4))
        p0[:, 0, 0] = p0[:, 1, 1] = r_var
        p0[:, 2, 2] = p0[:, 3, 3] = 1.0
        p = np.where(start[:, None, None], p0, p)
        hits = np.where(start, 1, np.where(lost, 0, hits))
        misses = np.where(start | lost, 0, misses)
        yaw_init = yaw_init & ~(start | lost)
        active = active | start
        # heading: alpha-beta filter on the velocity direction
        speed = np.hypot(x[:, 2], x[:, 3])
        meas = np.arctan2(x[:, 3], x[:, 2])
        moving = active & (speed >= cfg["yaw_min_speed"])
        pred = yaw + wz * dt
        res = _wrap(meas - pred)
        new_yaw = np.where(yaw_init, _wrap(pred + cfg["yaw_gain"] * res), meas)
        new_wz = np.where(yaw_init, wz + cfg["yaw_rate_gain"] * res / dt, 0.0)
        yaw = np.where(moving, new_yaw, np.where(active, yaw, 0.0))
        wz = np.where(moving, new_wz, 0.8 * wz)
        yaw_init = yaw_init | moving
        ok = active & (hits >= cfg["confirm_hits"]) & (misses <= cfg["valid_misses"])
        valid[:, i] = ok
        out[:, i] = np.where(ok[:, None], np.stack([x[:, 0], x[:, 1], yaw, x[:, 2], x[:, 3], wz], -1), 0.0)
    return Track(state=out, valid=valid)
