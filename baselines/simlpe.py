"""``simlpe``: DCT + MLP blocks on 20 past skeleton frames, a future-pose and an intent head (after siMLPe).

As in siMLPe (Guo et al.): an orthonormal DCT-II along time (all ``T`` coefficients kept), a
feature-wise linear layer in, ``blocks`` blocks of ``Linear(T -> T)`` + LayerNorm (over the
feature axis) with residuals and no other nonlinearity, the block layers initialised near zero,
a feature-wise linear layer out, the inverse DCT and a residual from the last observed frame.
The future head predicts the next ``future`` standardised frames (L2 loss on frames that exist);
the intent head pools the block output over time and classifies (cross-entropy). siMLPe's
time-reversal augmentation is deliberately off: reversed, an approach becomes a retreat.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
import torch
from torch import nn

from baselines.features import JOINT_CHANNELS, JOINTS, SkeletonInput
from baselines.torch_base import TorchBaseline
from baselines.training import present_frames

FEATURES = JOINTS * JOINT_CHANNELS
WINDOW_CHUNK = 128  # windows per step of the whole-episode path: 128 x 20 x 132 floats stay in L2


def dct_matrix(n: int) -> torch.Tensor:
    """(n, n) orthonormal DCT-II matrix ``D`` (``D @ x`` transforms along time; ``D.T`` inverts)."""
    k = torch.arange(n, dtype=torch.float64)[:, None]
    i = torch.arange(n, dtype=torch.float64)[None, :]
    d = torch.cos(math.pi * (2 * i + 1) * k / (2 * n)) * math.sqrt(2.0 / n)
    d[0] /= math.sqrt(2.0)
    return d.float()


class MLPBlock(nn.Module):
    """``x + LN(W x + b)`` on (B, T, D): a linear map along time, LayerNorm over the features.

    The same block as siMLPe's (which keeps (B, D, T) and normalises over D); holding time on
    axis 1 makes the temporal map one batched matrix product and the LayerNorm a contiguous,
    fused one. ``W`` starts near zero (xavier, gain 1e-8), so each block starts near identity.
    """

    def __init__(self, frames: int, dim: int) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.empty(frames, frames))
        nn.init.xavier_uniform_(self.weight, gain=1e-8)
        self.bias = nn.Parameter(torch.zeros(frames, 1))
        self.norm = nn.LayerNorm(dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.norm(torch.matmul(self.weight, x) + self.bias)


class SiMLPeNet(nn.Module):
    """DCT -> fc in -> MLP blocks -> (fc out -> IDCT -> future pose) and (time pool -> intent)."""

    def __init__(self, frames: int, blocks: int, future: int, hidden: int) -> None:
        super().__init__()
        self.inp = SkeletonInput()
        self.register_buffer("dct", dct_matrix(frames))
        self.fc_in = nn.Linear(FEATURES, FEATURES)
        self.blocks = nn.Sequential(*[MLPBlock(frames, FEATURES) for _ in range(blocks)])
        self.fc_out = nn.Linear(FEATURES, FEATURES)
        self.time_pool = nn.Linear(frames, 1)
        self.intent = nn.Sequential(nn.LayerNorm(FEATURES), nn.Linear(FEATURES, hidden), nn.GELU(),
                                    nn.Linear(hidden, 3))
        self.future = future

    def set_stats(self, train) -> None:
        self.inp.set_stats(present_frames(train, "skeleton"))

    def encode(self, skeleton: torch.Tensor, valid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        x = self.inp(skeleton, valid).flatten(2)  # (B, T, 132) standardised
        h = self.fc_in(torch.matmul(self.dct, x))  # (B, T, D): T DCT coefficients
        return x, self.blocks(h)

    def pooled(self, h: torch.Tensor) -> torch.Tensor:
        return torch.matmul(self.time_pool.weight, h)[:, 0] + self.time_pool.bias  # (B, D)

    def logits(self, skeleton: torch.Tensor, valid: torch.Tensor) -> dict[str, torch.Tensor]:
        x, h = self.encode(skeleton, valid)
        intent = self.intent(self.pooled(h))
        motion = torch.matmul(self.dct.t(), self.fc_out(h))  # (B, T, D) back in time
        future = x[:, -1:, :] + motion[:, : self.future]
        return {"intent": intent, "future": future}

    def forward(self, skeleton: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        _, h = self.encode(skeleton, valid)
        return torch.softmax(self.intent(self.pooled(h)), dim=-1)

    def episode_proba(self, skeleton: torch.Tensor, valid: torch.Tensor, window: int,
                      chunk: int = WINDOW_CHUNK) -> torch.Tensor:
        """:meth:`forward` of the causal window of every valid frame of whole episodes (E, F, ...), row-major order.

        ``fc_in(D x) = D (x W^T) + b``, so ``x W^T`` is computed once per frame (front padding: zero
        frames) and gathered; the blocks then run time-major, ``(T, B * 132)``, where each temporal
        layer is one GEMM and the LayerNorm a contiguous one (``chunk`` windows at a time, which keeps
        them in cache).
        """
        frames = self.dct.shape[0]
        if window != frames:
            raise ValueError(f"this network reads {frames} frames, not {window}")
        x = self.inp(skeleton, valid).flatten(2)  # (E, F, D) standardised, zero where not valid
        e, f, d = x.shape
        length = f + frames - 1
        x = torch.cat([x.new_zeros(e, frames - 1, d), x], dim=1).reshape(e * length, d)
        per_frame = torch.mm(x, self.fc_in.weight.t())
        rows, cols = np.nonzero(valid.numpy())
        starts = torch.from_numpy(rows * length + cols)  # a window's first padded frame
        offsets = torch.arange(frames)[:, None]
        bias = self.fc_in.bias.repeat(chunk)[None, :]
        out = []
        for first in range(0, len(starts), chunk):
            index = offsets + starts[None, first:first + chunk]  # (T, B)
            b = index.shape[1]
            h = torch.addmm(bias[:, : b * d], self.dct, per_frame[index.reshape(-1)].view(frames, b * d))
            for block in self.blocks:
                # block.bias adds one constant to each time row, which the LayerNorm over that row removes
                y = torch.mm(block.weight, h).view(frames, b, d)
                norm = block.norm
                h += nn.functional.layer_norm(y, (d,), norm.weight, norm.bias, norm.eps).view(frames, b * d)
            pooled = torch.addmm(self.time_pool.bias, self.time_pool.weight, h).view(b, d)
            out.append(torch.softmax(self.intent(pooled), dim=-1))
        return torch.cat(out) if out else torch.zeros(0, 3)


class SiMLPeModel(TorchBaseline):
    """siMLPe-style DCT + MLP on 20 skeleton frames, future-pose (L2) + intent (CE) heads."""

    name: ClassVar[str] = "simlpe"
    modality: ClassVar[str] = "skeleton"
    window: ClassVar[int] = 20
    defaults: ClassVar[dict] = {"blocks": 12, "future": 5, "hidden": 64, "pose_weight": 0.1,
                                "samples_per_epoch": 12000, "max_seconds": 300.0}

    def build_net(self) -> nn.Module:
        return SiMLPeNet(self.window, self.cfg["blocks"], self.cfg["future"], self.cfg["hidden"])

    def loss(self, net: nn.Module, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        out = net.logits(*self.torch_inputs(batch))
        ce = nn.functional.cross_entropy(out["intent"], batch["label"])
        if "future" not in batch:
            return ce
        mask = batch["future_valid"].float()
        target = net.inp(batch["future"].float(), mask).flatten(2)
        err = ((out["future"] - target) ** 2).mean(dim=-1)
        l2 = (err * mask).sum() / mask.sum().clamp_min(1.0)
        return ce + self.cfg["pose_weight"] * l2
