"""``lstm``: a 2-layer LSTM over 8-step LiDAR windows with an engagement and an intent head (after Zhao et al.).

The engagement head (sigmoid) predicts whether the person is *engaging* the robot at the
window's last frame, a target computed from the observed state alone, never from the label:
within ``engaged_radius`` (1.5 m) of the robot, or walking toward it (radial speed above
``approach_speed``, 0.3 m/s) while within 4 m. The intent head (softmax) gives the three
class probabilities. Training minimises ``CE(intent) + engagement_weight * BCE(engagement)``.
"""

from __future__ import annotations

from typing import ClassVar

import torch
from torch import nn

from baselines.features import LidarInput, lidar_features
from baselines.torch_base import TorchBaseline
from baselines.training import present_frames


class LSTMNet(nn.Module):
    """Linear + ReLU embedding, 2-layer LSTM, two heads on the last step."""

    def __init__(self, hidden: int, embed: int, layers: int, dropout: float) -> None:
        super().__init__()
        self.inp = LidarInput()
        self.embed = nn.Sequential(nn.Linear(LidarInput.dim, embed), nn.ReLU())
        self.lstm = nn.LSTM(embed, hidden, layers, batch_first=True, dropout=dropout)
        self.engagement = nn.Linear(hidden, 1)
        self.intent = nn.Linear(hidden, 3)

    def set_stats(self, train) -> None:
        self.inp.set_stats(present_frames(train, "lidar"))

    def logits(self, lidar: torch.Tensor, valid: torch.Tensor) -> dict[str, torch.Tensor]:
        out, _ = self.lstm(self.embed(self.inp(lidar, valid)))
        last = out[:, -1]
        return {"intent": self.intent(last), "engagement": self.engagement(last)[:, 0]}

    def forward(self, lidar: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
        return torch.softmax(self.logits(lidar, valid)["intent"], dim=-1)


def engagement_target(lidar_last: torch.Tensor, radius: float, approach_speed: float) -> torch.Tensor:
    """1.0 where the person at this frame is engaging the robot (see the module docstring), else 0.0."""
    f = lidar_features(lidar_last[:, None, :])[:, 0]
    distance, radial = f[:, 4], f[:, 11]
    return ((distance <= radius) | ((radial >= approach_speed) & (distance <= 4.0))).float()


class LSTMModel(TorchBaseline):
    """2-layer LSTM on 8-step LiDAR windows, engagement + intent heads."""

    name: ClassVar[str] = "lstm"
    modality: ClassVar[str] = "lidar"
    window: ClassVar[int] = 8
    defaults: ClassVar[dict] = {"hidden": 48, "embed": 32, "layers": 2, "dropout": 0.1, "engagement_weight": 0.5,
                                "engaged_radius": 1.5, "approach_speed": 0.3, "max_seconds": 200.0}

    def build_net(self) -> nn.Module:
        c = self.cfg
        return LSTMNet(c["hidden"], c["embed"], c["layers"], c["dropout"])

    def loss(self, net: nn.Module, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        out = net.logits(*self.torch_inputs(batch))
        target = engagement_target(batch["lidar"][:, -1].float(), self.cfg["engaged_radius"],
                                   self.cfg["approach_speed"])
        ce = nn.functional.cross_entropy(out["intent"], batch["label"])
        bce = nn.functional.binary_cross_entropy_with_logits(out["engagement"], target)
        return ce + self.cfg["engagement_weight"] * bce
