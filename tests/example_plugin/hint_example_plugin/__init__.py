"""An example third-party HINT-Bench model: a two-parameter rule on the radial speed toward the robot.

It walks through docs/adding-a-model.md: subclass ``hint_eval.api.Model``, declare ``name``,
``modality`` and ``window``, implement ``fit``/``predict_proba``/``save``/``load``, and register
the class in ``pyproject.toml`` under ``[project.entry-points."hint_bench.models"]``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hint_eval.api import Model, last_frames


class ApproachModel(Model):
    """Collaborative if walking toward the robot, adversarial if walking past it, neutral when slow."""

    name = "approach"
    modality = "lidar"
    window = 5
    trainable = True

    def __init__(self, slow: float = 0.2, toward: float = 0.5) -> None:
        self.slow, self.toward = slow, toward

    def _features(self, batch):
        cut = last_frames(batch, self.window, ("lidar", "valid"))
        lidar, valid = cut["lidar"], cut["valid"]
        n = np.maximum(valid.sum(axis=1), 1)
        v = (lidar[..., 6:8] * valid[..., None]).sum(axis=1) / n[:, None]
        last = lidar[:, -1]
        to_robot = last[:, 0:2] - last[:, 3:5]
        dist = np.maximum(np.linalg.norm(to_robot, axis=1), 1e-6)
        speed = np.linalg.norm(v, axis=1)
        radial = (v * to_robot).sum(axis=1) / dist
        return speed, radial / np.maximum(speed, 1e-6)

    def fit(self, train, val=None, seed=0):
        # pick the "toward" threshold with the best accuracy on the last frame of each training episode
        from hint_data.windows import causal_windows

        speeds, cosines, labels = [], [], []
        for e, _f, batch in causal_windows(train, self.window, ("lidar",), batch_size=65536):
            s, c = self._features(batch)
            speeds.append(s)
            cosines.append(c)
            labels.append(train.label[e])
        s, c, y = map(np.concatenate, (speeds, cosines, labels))
        best = max(np.linspace(0.1, 0.95, 18), key=lambda t: (self._rule(s, c, self.slow, t) == y).mean())
        self.toward = float(best)
        return self

    @staticmethod
    def _rule(speed, cosine, slow, toward):
        out = np.where(cosine >= toward, 1, 0)
        return np.where(speed < slow, 2, out)

    def predict_proba(self, batch):
        speed, cosine = self._features(batch)
        classes = self._rule(speed, cosine, self.slow, self.toward)
        p = np.full((len(classes), 3), 0.1)
        p[np.arange(len(classes)), classes] = 0.8
        return p

    def save(self, path):
        folder = Path(path)
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / ".approach.json.tmp"
        tmp.write_text(json.dumps({"slow": self.slow, "toward": self.toward}))
        tmp.replace(folder / "approach.json")

    @classmethod
    def load(cls, path):
        return cls(**json.loads((Path(path) / "approach.json").read_text()))
