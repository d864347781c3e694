"""Input features computed inside the networks (so the exported graph normalises its own inputs).

LiDAR: the 9-D state becomes 13 per-frame features: human position in the lab, position
relative to the robot and distance, heading (cos, sin), velocities, speed and the radial /
tangential velocity with respect to the robot. Skeleton: the 33 landmarks' (x, y, z,
visibility). Both are standardised with statistics of the training split, stored in the
network as buffers, and zeroed on front padding; the validity flag is appended as a channel.
"""

from __future__ import annotations

import torch
from torch import nn

LIDAR_FEATURES = 13
JOINTS = 33
JOINT_CHANNELS = 4


def lidar_features(lidar: torch.Tensor) -> torch.Tensor:
    """(B, W, 9) state -> (B, W, 13) features (see the module docstring)."""
    x_r, y_r = lidar[..., 0], lidar[..., 1]
    x_h, y_h, yaw = lidar[..., 3], lidar[..., 4], lidar[..., 5]
    vx, vy, wz = lidar[..., 6], lidar[..., 7], lidar[..., 8]
    dx, dy = x_h - x_r, y_h - y_r
    d = torch.sqrt(dx * dx + dy * dy + 1e-6)
    speed = torch.sqrt(vx * vx + vy * vy + 1e-6)
    radial = -(dx * vx + dy * vy) / d  # > 0 when walking toward the robot
    tangential = (dx * vy - dy * vx) / d
    return torch.stack(
        [x_h, y_h, dx, dy, d, torch.cos(yaw), torch.sin(yaw), vx, vy, wz, speed, radial, tangential], dim=-1
    )


def skeleton_features(skeleton: torch.Tensor) -> torch.Tensor:
    """(B, W, 135) flattened landmarks -> (B, W, 33, 4) (x, y, z, visibility); the 3 pad values are dropped."""
    return skeleton[..., : JOINTS * JOINT_CHANNELS].reshape(skeleton.shape[0], skeleton.shape[1], JOINTS,
                                                            JOINT_CHANNELS)


class Standardise(nn.Module):
    """``(x - mean) / std`` with stored statistics, then zero where the frame is padding."""

    def __init__(self, dims: tuple[int, ...]) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(dims))
        self.register_buffer("std", torch.ones(dims))

    def set_stats(self, values: torch.Tensor) -> None:
        """Fit the statistics on ``values`` (N, *dims) of real (non-padding) frames."""
        self.mean.copy_(values.mean(dim=0))
        self.std.copy_(values.std(dim=0).clamp_min(1e-3))

    def forward(self, x: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        z = (x - self.mean) / self.std
        mask = valid.reshape(valid.shape + (1,) * (z.dim() - valid.dim()))
        return z * mask


class LidarInput(nn.Module):
    """(lidar (B, W, 9), valid (B, W)) -> standardised features with the validity flag, (B, W, 14)."""

    dim = LIDAR_FEATURES + 1

    def __init__(self) -> None:
        super().__init__()
        self.norm = Standardise((LIDAR_FEATURES,))

    def set_stats(self, frames: torch.Tensor) -> None:
        """Fit on (N, 1, 9) real LiDAR frames."""
        self.norm.set_stats(lidar_features(frames)[:, 0])

    def forward(self, lidar: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        z = self.norm(lidar_features(lidar), valid)
        return torch.cat([z, valid.unsqueeze(-1)], dim=-1)


class SkeletonInput(nn.Module):
    """(skeleton (B, W, 135), valid (B, W)) -> standardised landmarks (B, W, 33, 4), zero on padding."""

    def __init__(self) -> None:
        super().__init__()
        self.norm = Standardise((JOINTS, JOINT_CHANNELS))

    def set_stats(self, frames: torch.Tensor) -> None:
        """Fit on (N, 1, 135) real skeleton frames."""
        self.norm.set_stats(skeleton_features(frames)[:, 0])

    def forward(self, skeleton: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        return self.norm(skeleton_features(skeleton), valid)
