"""``stgcnn``: spatio-temporal graph convolutions over the MediaPipe landmark graph (after Yan et al.).

The 35 MediaPipe pose connections leave three components (face 0-8, mouth 9-10, body 11-32);
they are bridged by nose-shoulder (0-11, 0-12) and mouth-nose (9-0, 10-0) edges so that the
spatial partition reaches every joint. Partitioning follows the ST-GCN "spatial" strategy
(K = 3: the joint and neighbours at its own hop distance to the torso {11, 12, 23, 24},
centripetal neighbours, centrifugal neighbours), adjacency normalised as ``A D^-1``, with a learnable
edge-importance mask per block. Three blocks (graph conv, temporal conv, batch norm, residual)
over the last ``window`` frames, then a pooled softmax head.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import torch
from torch import nn

from baselines import stgcnn_frames
from baselines.features import JOINT_CHANNELS, JOINTS, SkeletonInput
from baselines.torch_base import TorchBaseline
from baselines.training import present_frames

POSE_EDGES: tuple[tuple[int, int], ...] = (
    (0, 1), (1, 2), (2, 3), (3, 7), (0, 4), (4, 5), (5, 6), (6, 8), (9, 10), (11, 12), (11, 13), (13, 15),
    (15, 17), (15, 19), (15, 21), (17, 19), (12, 14), (14, 16), (16, 18), (16, 20), (16, 22), (18, 20),
    (11, 23), (12, 24), (23, 24), (23, 25), (24, 26), (25, 27), (26, 28), (27, 29), (28, 30), (29, 31),
    (30, 32), (27, 31), (28, 32),
)
BRIDGES: tuple[tuple[int, int], ...] = ((0, 11), (0, 12), (9, 0), (10, 0))
CENTRE: tuple[int, ...] = (11, 12, 23, 24)


def hop_distance(edges: tuple[tuple[int, int], ...], n: int = JOINTS) -> np.ndarray:
    """(n, n) shortest path lengths in hops (inf where disconnected)."""
    adj = np.zeros((n, n), bool)
    for i, j in edges:
        adj[i, j] = adj[j, i] = True
    dist = np.full((n, n), np.inf)
    np.fill_diagonal(dist, 0)
    reach = np.eye(n, dtype=bool)
    for d in range(1, n):
        reach = reach | (reach.astype(int) @ adj.astype(int) > 0)
        dist[(dist == np.inf) & reach] = d
    return dist


def spatial_partitions(edges: tuple[tuple[int, int], ...] = POSE_EDGES + BRIDGES) -> np.ndarray:
    """(3, V, V) ST-GCN spatial-strategy adjacency, normalised as ``A D^-1`` before partitioning."""
    hop = hop_distance(edges)
    if np.isinf(hop).any():
        raise ValueError("the landmark graph is disconnected; bridge its components")
    adjacency = (hop <= 1).astype(np.float64)
    normalised = adjacency / adjacency.sum(axis=0, keepdims=True)  # A D^-1 (column degrees)
    to_centre = hop[:, list(CENTRE)].min(axis=1)
    a = np.zeros((3, JOINTS, JOINTS))
    for j in range(JOINTS):
        for i in range(JOINTS):
            if hop[j, i] > 1:
                continue
            if to_centre[j] == to_centre[i]:
                k = 0  # the joint itself and neighbours at the same distance (ST-GCN's root set)
            elif to_centre[j] > to_centre[i]:
                k = 1  # centripetal
            else:
                k = 2  # centrifugal
            a[k, j, i] = normalised[j, i]
    return a.astype(np.float32)


class GraphConv(nn.Module):
    """``sum_k W_k x A_k`` over joints, with a learnable importance mask on the adjacency.

    The joints are aggregated first (``x A_k`` on the input channels) and one 1x1 convolution
    over the ``K * c_in`` aggregated channels then applies every ``W_k``: the same operator as
    ST-GCN's conv-then-aggregate, with fewer operations whenever ``c_in <= c_out``.
    """

    def __init__(self, c_in: int, c_out: int, partitions: torch.Tensor) -> None:
        super().__init__()
        self.k = partitions.shape[0]
        self.register_buffer("A", partitions)
        self.importance = nn.Parameter(torch.ones_like(partitions))
        self.conv = nn.Conv2d(c_in * self.k, c_out, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # x (B, C, T, V)
        b, c, t, v = x.shape
        a = (self.A * self.importance).unsqueeze(0)  # (1, K, V, V)
        y = torch.matmul(x.reshape(b, 1, c * t, v), a)  # (B, K, C*T, V)
        return self.conv(y.reshape(b, self.k * c, t, v))


class STBlock(nn.Module):
    """Graph conv -> BN -> ReLU -> temporal conv -> BN -> dropout, plus residual, ReLU."""

    def __init__(self, c_in: int, c_out: int, partitions: torch.Tensor, kernel: int, dropout: float) -> None:
        super().__init__()
        self.gcn = GraphConv(c_in, c_out, partitions)
        self.tcn = nn.Sequential(
            nn.BatchNorm2d(c_out), nn.ReLU(), nn.Conv2d(c_out, c_out, (kernel, 1), padding=(kernel // 2, 0)),
            nn.BatchNorm2d(c_out), nn.Dropout(dropout),
        )
        self.residual = nn.Identity() if c_in == c_out else nn.Sequential(nn.Conv2d(c_in, c_out, 1),
                                                                         nn.BatchNorm2d(c_out))
        self.relu = nn.ReLU()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.relu(self.tcn(self.gcn(x)) + self.residual(x))


class STGCNNet(nn.Module):
    """Three ST-GCN blocks over (x, y, z, visibility) of 33 joints, pooled softmax head."""

    def __init__(self, channels: tuple[int, ...], kernel: int, dropout: float) -> None:
        super().__init__()
        self.inp = SkeletonInput()
        partitions = torch.from_numpy(spatial_partitions())
        dims = (JOINT_CHANNELS + 1, *channels)
        self.blocks = nn.Sequential(*[STBlock(dims[i], dims[i + 1], partitions, kernel, dropout)
                                      for i in range(len(channels))])
        self.head = nn.Linear(channels[-1], 3)

    def set_stats(self, train) -> None:
        self.inp.set_stats(present_frames(train, "skeleton"))

    def logits(self, skeleton: torch.Tensor, valid: torch.Tensor) -> dict[str, torch.Tensor]:
        x = self.inp(skeleton, valid)  # (B, T, V, 4)
        flag = valid[:, :, None, None].expand(-1, -1, JOINTS, 1)
        x = torch.cat([x, flag], dim=-1).permute(0, 3, 1, 2)  # (B, 5, T, V)
        z = self.blocks(x).mean(dim=(2, 3))
        return {"intent": self.head(z)}

    def forward(self, skeleton: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        return torch.softmax(self.logits(skeleton, valid)["intent"], dim=-1)

    def episode_proba(self, skeleton: torch.Tensor, valid: torch.Tensor, window: int) -> torch.Tensor:
        """:meth:`forward` of the causal window of every valid frame of whole episodes (E, F, ...), sharing the
        per-frame work of overlapping windows (:mod:`baselines.stgcnn_frames`)."""
        return stgcnn_frames.episode_proba(self, skeleton, valid, window)


class STGCNNModel(TorchBaseline):
    """ST-GCN on the last 10 skeleton frames."""

    name: ClassVar[str] = "stgcnn"
    modality: ClassVar[str] = "skeleton"
    window: ClassVar[int] = 10
    defaults: ClassVar[dict] = {"channels": [16, 16, 32], "kernel": 3, "dropout": 0.1,
                                "samples_per_epoch": 8000, "max_seconds": 400.0}

    def build_net(self) -> nn.Module:
        return STGCNNet(tuple(self.cfg["channels"]), self.cfg["kernel"], self.cfg["dropout"])
