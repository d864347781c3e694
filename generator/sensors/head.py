"""The robot's head pan: a TIAGo-like head that turns the camera toward the tracked person.

With ``sensors.camera.pan_follows_track`` (off in 1.0, on in 2.0) the head pans, relative to the
robot heading, toward the bearing of the laser track of the previous frame (causal: the head
moves on what the robot knew), at most ``pan_rate_deg_s`` and within ``+-pan_limit_deg``. While
the track is not valid the head holds its angle. The head starts centred.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def head_pan(track_xy: np.ndarray, valid: np.ndarray, robot_pose: np.ndarray, config: dict[str, Any],
             rate_hz: int) -> np.ndarray:
    """(E, T) head pan angle (rad, counter-clockwise from the robot heading) for tracked positions.

    Args:
        track_xy: (E, T, 2) tracked person position in the lab frame (ignored where not ``valid``).
        valid: (E, T) bool, the track is valid.
        robot_pose: (E, 3) each episode's robot ``x, y, yaw`` (or one (3,) pose for all).
        config: the sim config (``sensors.camera``).
        rate_hz: frames per second.
    """
    cam = config["sensors"]["camera"]
    limit = math.radians(cam["pan_limit_deg"])
    step = math.radians(cam["pan_rate_deg_s"]) / rate_hz
    robot_pose = np.broadcast_to(np.asarray(robot_pose, np.float64).reshape(-1, 3), (len(valid), 3))
    rel = track_xy - robot_pose[:, None, :2]
    bearing = np.arctan2(rel[..., 1], rel[..., 0]) - robot_pose[:, None, 2]
    bearing = np.clip((bearing + np.pi) % (2 * np.pi) - np.pi, -limit, limit)
    e, t = valid.shape
    pan = np.zeros((e, t))
    current = np.zeros(e)
    for f in range(1, t):
        wanted = np.where(valid[:, f - 1], bearing[:, f - 1], current)
        current = current + np.clip(wanted - current, -step, step)
        pan[:, f] = current
    return pan
