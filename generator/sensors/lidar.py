"""A planar laser on the stationary robot, ray-cast against the walls and the human's two legs.

The robot and the room do not move during an episode, so the wall part of a scan is the same every
frame: it is computed once per episode (:class:`LidarGeometry`; the 3.0 world draws the robot's pose
per episode). Each frame only the beams inside the angular span of the
two leg circles are ray-cast (a fixed-width window of beams around each leg), vectorized over
episodes, frames and beams. Beams outside those windows return the static wall range plus range
noise; the detector's background margin is far above that noise (ten standard deviations at the
defaults), so they are never foreground and are not materialised.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from generator.sensors.gait import HIP_WIDTH, Gait, shin_offsets


@dataclass(frozen=True)
class LidarGeometry:
    """The static part of each episode's scan: beam angles (lab frame) and the wall range of every beam."""

    origin: np.ndarray  # (E, 2) laser position in the lab frame
    angles: np.ndarray  # (E, B) beam directions in the lab frame, rad
    wall_range: np.ndarray  # (E, B) range to the nearest wall, m (inf beyond range_max)
    resolution: float  # rad between beams
    window: int  # beams ray-cast around each leg
    cfg: dict[str, Any]

    @cached_property
    def cos(self) -> np.ndarray:
        return np.cos(self.angles).astype(np.float32)

    @cached_property
    def sin(self) -> np.ndarray:
        return np.sin(self.angles).astype(np.float32)

    @cached_property
    def wall32(self) -> np.ndarray:
        return self.wall_range.astype(np.float32)

    @property
    def n_beams(self) -> int:
        return int(self.angles.shape[-1])

    def rows(self, e: int) -> np.ndarray:
        """(e,) the pose row of each of ``e`` episodes: its own, or the one pose a geometry of one laser has."""
        return np.zeros(e, np.intp) if len(self.origin) == 1 else np.arange(e)


def lidar_geometry(config: dict[str, Any], robot_pose: np.ndarray) -> LidarGeometry:
    """Beam angles and the precomputed wall ranges for lasers at ``robot_pose`` (E, 3) ``x, y, yaw`` (or one (3,)
    pose for every episode)."""
    robot_pose = np.asarray(robot_pose, dtype=np.float64).reshape(-1, 3)
    cfg = config["sensors"]["lidar"]
    width, length = config["world"]["lab_width"], config["world"]["lab_length"]
    half = math.radians(cfg["fov_deg"]) / 2.0
    res = math.radians(cfg["resolution_deg"])
    n = round(2 * half / res) + 1
    angles = robot_pose[:, 2:3] + np.linspace(-half, half, n)
    c, s = np.cos(angles), np.sin(angles)
    x0, y0 = robot_pose[:, 0:1], robot_pose[:, 1:2]
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(c > 1e-12, (width - x0) / c, np.where(c < -1e-12, -x0 / c, np.inf))
        ty = np.where(s > 1e-12, (length - y0) / s, np.where(s < -1e-12, -y0 / s, np.inf))
    wall = np.minimum(tx, ty)
    wall = np.where(wall > cfg["range_max"], np.inf, wall)
    # Widest angular span of a leg: the legs cannot come closer than the robot's radius.
    nearest = max(config["robot"]["radius"], 1.05 * cfg["leg_radius"])
    span = math.asin(min(1.0, cfg["leg_radius"] / nearest))
    window = 2 * math.ceil(span / res) + 3
    return LidarGeometry(origin=robot_pose[:, :2].copy(), angles=angles, wall_range=wall, resolution=res,
                         window=window, cfg=cfg)


def leg_positions(human_xy: np.ndarray, human_yaw: np.ndarray, g: Gait, config: dict[str, Any]) -> np.ndarray:
    """(E, T, 2, 2) lab-frame centres of the left and right shin at the laser's height.

    The shins sit half a hip width either side of the body centre and swing fore and aft with the
    same leg kinematics as the skeleton (:func:`generator.sensors.gait.leg_joints`), cut at the
    laser's height.
    """
    height = config["human"]["height"]
    fwd = np.stack([np.cos(human_yaw), np.sin(human_yaw)], axis=-1)  # (E, T, 2)
    left = np.stack([-np.sin(human_yaw), np.cos(human_yaw)], axis=-1)
    swing = shin_offsets(g, height, config["sensors"]["lidar"]["height"])  # (E, T, 2)
    lateral = np.array([0.5, -0.5]) * HIP_WIDTH * height  # left, right
    return (human_xy[:, :, None, :] + swing[..., None] * fwd[:, :, None, :]
            + lateral[None, None, :, None] * left[:, :, None, :])


@dataclass(frozen=True)
class ScanWindows:
    """The ray-cast part of every scan: ``K`` beams per frame, sorted by beam index.

    Attributes:
        index: (E, T, K) beam index, increasing and distinct along K (may fall outside 0..B-1).
        ranges: (E, T, K) float32 measured range with noise, m (inf: no return).
        valid: (E, T, K) bool, the beam is inside the field of view.
    """

    index: np.ndarray
    ranges: np.ndarray
    valid: np.ndarray


def window_size(geometry: LidarGeometry) -> int:
    """Beams ray-cast per frame (two legs)."""
    return 2 * geometry.window


def scan_legs(geometry: LidarGeometry, legs: np.ndarray, range_noise: np.ndarray) -> ScanWindows:
    """Ray-cast the beam windows around both legs ``legs`` (E, T, 2, 2).

    ``range_noise`` (E, T, K) holds standard-normal draws, scaled here by the config's range
    noise; the same draws at every noise level keep the levels paired.
    """
    cfg = geometry.cfg
    pose = geometry.rows(len(legs))
    rel = legs - geometry.origin[pose, None, None, :]  # (E, T, 2, 2)
    bearing = np.arctan2(rel[..., 1], rel[..., 0])
    # Angle from the first beam, wrapped so that the blind sector is split evenly at both ends.
    first = geometry.angles[pose, 0, None, None]
    gap = 2 * np.pi - (geometry.angles[pose, -1, None, None] - first)
    offset = np.mod(bearing - first + gap / 2, 2 * np.pi) - gap / 2
    centre = np.rint(offset / geometry.resolution).astype(np.int32)  # (E, T, 2)
    w = geometry.window
    half = w // 2
    lower, upper = centre.min(axis=-1), centre.max(axis=-1)
    steps = np.arange(2 * w, dtype=np.int32)
    # Overlapping windows become one contiguous run of 2w beams from the lower one; separate
    # windows are laid side by side. Either way the beams are sorted and distinct.
    apart = (upper - lower) >= w
    index = np.where(apart[..., None],
                     np.where(steps < w, lower[..., None] - half + steps, upper[..., None] - half + steps - w),
                     lower[..., None] - half + steps)
    valid = (index >= 0) & (index < geometry.n_beams)
    safe = np.clip(index, 0, geometry.n_beams - 1)
    episode = pose[:, None, None]
    c, s = geometry.cos[episode, safe], geometry.sin[episode, safe]
    true = geometry.wall32[episode, safe]
    r2 = np.float32(cfg["leg_radius"] ** 2)
    rel32 = rel.astype(np.float32)  # float32 halves the memory traffic; ranges stay exact to ~1 um
    for leg in range(2):
        px, py = rel32[:, :, leg, 0, None], rel32[:, :, leg, 1, None]
        proj = px * c + py * s
        perp2 = (px * px + py * py) - proj * proj
        dist = proj - np.sqrt(np.maximum(r2 - perp2, 0.0))
        true = np.where((perp2 <= r2) & (proj > 0) & (dist < true), dist, true)
    measured = true + np.float32(cfg["range_noise"]) * range_noise.astype(np.float32, copy=False)
    measured = np.where((measured < cfg["range_min"]) | (measured > cfg["range_max"]), np.inf, measured)
    return ScanWindows(index=index, ranges=measured, valid=valid)
