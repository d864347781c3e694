"""The head cues a model can read from the skeleton stream: where the face points, relative to the robot and the torso.

The skeleton holds camera-frame landmarks (x right, y down, z forward) and the camera is on the
robot, so the way from a person's head to the robot is the way to the camera's origin. The face's
yaw is the rotation that best fits the face landmarks seen (visibility above ``generator.sensors.skeleton.VISIBLE``) to
the face template (a weighted 2-D Procrustes fit in the camera's x-z plane: the nose ahead of the
eyes, the eyes and ears either side); the torso faces perpendicular to the shoulder line. Angles
in the x-z plane are measured from +z toward +x. These are the per-frame series behind the
skeleton summaries of the 3.0 audit (docs/design.md's release-3.0 section: head yaw to the robot's bearing,
head minus torso yaw, share of frames looking at the robot) and of ``bench/cue_channels.py``.
"""

from __future__ import annotations

import numpy as np

from generator.sensors.skeleton import FACE_TEMPLATE, VISIBLE

LOOKING_DEG = 20.0  # a face within this of the way to the robot looks at the robot
MIN_FACE = 3  # face landmarks needed to read the head's yaw


def _wrap(angle: np.ndarray) -> np.ndarray:
    return (angle + np.pi) % (2 * np.pi) - np.pi


def _landmarks(skeleton: np.ndarray) -> np.ndarray:
    return skeleton[..., :132].reshape(*skeleton.shape[:-1], 33, 4).astype(np.float64)


def face_yaw(skeleton: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(...,) yaw of the face in the camera's x-z plane and the centre's (x, z) (..., 2); NaN where fewer
    than ``MIN_FACE`` face landmarks are seen."""
    lm = _landmarks(skeleton)[..., :11, :]
    w = (lm[..., 3] > VISIBLE).astype(np.float64)
    n = w.sum(-1)
    safe = np.maximum(n, 1.0)[..., None]
    p = lm[..., [0, 2]]
    pc = (w[..., None] * p).sum(-2) / safe
    qc = (w[..., None] * FACE_TEMPLATE).sum(-2) / safe
    dp, dq = p - pc[..., None, :], FACE_TEMPLATE - qc[..., None, :]
    cross = (w * (dq[..., 0] * dp[..., 1] - dq[..., 1] * dp[..., 0])).sum(-1)
    dot = (w * (dq * dp).sum(-1)).sum(-1)
    # the template's (forward, left) maps onto (x, z) by the rotation psi = pi/2 - yaw
    yaw = _wrap(np.pi / 2 - np.arctan2(cross, dot))
    ok = n >= MIN_FACE
    return np.where(ok, yaw, np.nan), np.where(ok[..., None], pc, np.nan)


def head_to_robot(skeleton: np.ndarray) -> np.ndarray:
    """(...,) angle (rad, in [-pi, pi)) between the face direction and the way from the head to the robot;
    NaN where the face is not seen."""
    yaw, centre = face_yaw(skeleton)
    return _wrap(yaw - np.arctan2(-centre[..., 0], -centre[..., 1]))


def torso_yaw(skeleton: np.ndarray) -> np.ndarray:
    """(...,) yaw of the torso in the camera's x-z plane: perpendicular to the shoulder line."""
    lm = _landmarks(skeleton)
    shoulders = lm[..., 11, :] - lm[..., 12, :]  # right to left shoulder
    return np.arctan2(shoulders[..., 2], -shoulders[..., 0])


def head_minus_torso(skeleton: np.ndarray) -> np.ndarray:
    """(...,) yaw of the face relative to the torso (rad): positive when the head turns to the person's left."""
    # angles in the camera's x-z plane run clockwise seen from above, so the person's left is negative
    return -_wrap(face_yaw(skeleton)[0] - torso_yaw(skeleton))


def face_visibility(skeleton: np.ndarray) -> np.ndarray:
    """(...,) mean visibility of the 11 face landmarks (0 where no person is in view)."""
    return skeleton[..., 3:44:4].astype(np.float64).mean(-1)


def looking_at_robot(skeleton: np.ndarray) -> np.ndarray:
    """(...,) bool: the face is seen and points within ``LOOKING_DEG`` of the robot."""
    with np.errstate(invalid="ignore"):
        return np.abs(head_to_robot(skeleton)) < np.radians(LOOKING_DEG)
