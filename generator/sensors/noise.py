"""Per-episode random streams and the noise levels of docs/design.md section 4.

Every random draw of the sensors comes from ``numpy.random.default_rng([episode_seed, stream])``,
one stream per purpose, so an episode's sensor data depend only on its own seed: not on which
other episodes share its batch or worker, nor on the noise levels computed beside it. The noise
level sigma (m) is added on top of the config's baseline noise to every person detection before
tracking, to the odometry position and to every skeleton landmark's x, y, z; the trajectories,
scans and gait are the same at every level (paired).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

STREAMS = {"gait": 1, "range": 2, "cues": 3, "landmarks": 4, "odometry": 5,
           # the 3.0 head and pose estimator (new streams, so the draws of 1.0 and 2.0 stay as they were)
           "glances": 6, "leads": 7, "head_error": 8, "pose_offset": 9, "occluded": 10, "visibility": 11}


def level_stream(sigma: float, base: int) -> int:
    """Stream id for the draws of noise level ``sigma`` (independent of the other levels)."""
    return 1000 * base + round(sigma * 1000)


def normals(seeds: np.ndarray, stream: int, shape: Sequence[int], dtype: type = np.float64) -> np.ndarray:
    """(E, *shape) standard-normal draws, episode ``e`` from its own stream."""
    return np.stack([np.random.default_rng([int(s), stream]).standard_normal(tuple(shape), dtype=dtype)
                     for s in seeds])


def uniforms(seeds: np.ndarray, stream: int, shape: Sequence[int]) -> np.ndarray:
    """(E, *shape) uniform draws in [0, 1), episode ``e`` from its own stream."""
    return np.stack([np.random.default_rng([int(s), stream]).random(tuple(shape)) for s in seeds])


def odometry(robot_pose: np.ndarray, seeds: np.ndarray, n_frames: int, config: dict[str, Any],
             sigma: float) -> np.ndarray:
    """(E, T, 3) odometry ``x_R, y_R, yaw_R``: each episode's true pose ``robot_pose`` (E, 3) plus baseline
    noise plus the level's sigma."""
    cfg = config["sensors"]["odometry"]
    base = normals(seeds, STREAMS["odometry"], (n_frames, 3))
    robot_pose = np.broadcast_to(np.asarray(robot_pose, np.float64).reshape(-1, 3), (len(seeds), 3))
    pose = robot_pose[:, None, :] + base * np.array([cfg["position_noise"], cfg["position_noise"],
                                                         cfg["yaw_noise"]])
    if sigma > 0:
        pose[..., :2] += sigma * normals(seeds, level_stream(sigma, 2), (n_frames, 2))
    return pose


def detection_noise(detections: np.ndarray, seeds: np.ndarray, sigma: float) -> np.ndarray:
    """``detections`` (E, T, D, 2) with Gaussian noise of std ``sigma`` added to every detection."""
    if sigma <= 0:
        return detections
    return detections + sigma * normals(seeds, level_stream(sigma, 1), detections.shape[1:])
