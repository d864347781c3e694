"""``trans``: a transformer encoder over the past 10 LiDAR states (after Aksan et al.).

Per-frame features (:class:`baselines.features.LidarInput`) are embedded to ``d_model``, given
a learned position embedding, passed through a small pre-norm transformer encoder, and the
valid frames are mean-pooled into a softmax intent head.
"""

from __future__ import annotations

from typing import ClassVar

import torch
from torch import nn

from baselines.features import LidarInput
from baselines.torch_base import TorchBaseline
from baselines.training import present_frames


class TransNet(nn.Module):
    """Embedding + position + TransformerEncoder + masked mean pool + linear head."""

    def __init__(self, window: int, d_model: int, heads: int, layers: int, ff: int, dropout: float) -> None:
        super().__init__()
        self.inp = LidarInput()
        self.embed = nn.Linear(LidarInput.dim, d_model)
        self.pos = nn.Parameter(torch.zeros(1, window, d_model))
        layer = nn.TransformerEncoderLayer(d_model, heads, ff, dropout, batch_first=True, norm_first=True)
        self.encoder = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        self.norm = nn.LayerNorm(d_model)
        self.head = nn.Linear(d_model, 3)

    def set_stats(self, train) -> None:
        self.inp.set_stats(present_frames(train, "lidar"))

    def logits(self, lidar: torch.Tensor, valid: torch.Tensor) -> dict[str, torch.Tensor]:
        z = self.encoder(self.embed(self.inp(lidar, valid)) + self.pos)
        w = valid.unsqueeze(-1)
        pooled = (self.norm(z) * w).sum(dim=1) / w.sum(dim=1).clamp_min(1.0)
        return {"intent": self.head(pooled)}

    def forward(self, lidar: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        return torch.softmax(self.logits(lidar, valid)["intent"], dim=-1)


class TransModel(TorchBaseline):
    """Transformer encoder on the last 10 LiDAR states."""

    name: ClassVar[str] = "trans"
    modality: ClassVar[str] = "lidar"
    window: ClassVar[int] = 10
    defaults: ClassVar[dict] = {"d_model": 32, "heads": 4, "layers": 2, "ff": 64, "dropout": 0.1,
                                "samples_per_epoch": 20000, "max_seconds": 240.0}

    def build_net(self) -> nn.Module:
        c = self.cfg
        return TransNet(self.window, c["d_model"], c["heads"], c["layers"], c["ff"], c["dropout"])
