"""``fusion``: late fusion, the average of the ``lstm`` (LiDAR) and ``stgcnn`` (skeleton) probabilities.

It has no weights of its own: ``pretrained()`` loads the shipped ``lstm`` and ``stgcnn``
weights, ``fit`` trains both components, ``save`` writes them into ``lstm/`` and ``stgcnn/``
sub-folders.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from baselines.lstm import LSTMModel
from baselines.stgcnn import STGCNNModel
from baselines.torch_base import CODE_URL
from hint_eval.api import Batch, Model, ModelLoadError
from schemas.kit.atomic import write_bytes_atomically


class FusionModel(Model):
    """Mean of LSTM-on-LiDAR and ST-GCN-on-skeleton probabilities."""

    name: ClassVar[str] = "fusion"
    modality: ClassVar[str] = "both"
    window: ClassVar[int] = max(LSTMModel.window, STGCNNModel.window)
    code_url: ClassVar[str] = CODE_URL
    devices: ClassVar[tuple[str, ...]] = ("cpu", "gpu")
    components: ClassVar[tuple[str, ...]] = (LSTMModel.name, STGCNNModel.name)

    def __init__(self, lidar: Model | None = None, skeleton: Model | None = None) -> None:
        self.lidar_model = lidar if lidar is not None else LSTMModel()
        self.skeleton_model = skeleton if skeleton is not None else STGCNNModel()
        self.window = max(self.lidar_model.window, self.skeleton_model.window)  # the components' own windows
        self.training_info: dict[str, Any] = {}

    @property
    def parts(self) -> tuple[Model, Model]:
        return self.lidar_model, self.skeleton_model

    def fit(self, train: Any, val: Any = None, seed: int = 0, progress: bool = False) -> FusionModel:
        """Train both components (same data and seed)."""
        for model in self.parts:
            model.fit(train, val, seed=seed, progress=progress)
        self.training_info = {"components": {m.name: m.training_info for m in self.parts}}
        return self

    def predict_proba(self, batch: Batch) -> np.ndarray:
        return self.combine({m.name: m.predict_proba(batch) for m in self.parts})

    @classmethod
    def combine(cls, probabilities: dict[str, np.ndarray]) -> np.ndarray:
        """The mean of the ``lstm`` and ``stgcnn`` probabilities."""
        a = np.asarray(probabilities[LSTMModel.name], np.float32)
        b = np.asarray(probabilities[STGCNNModel.name], np.float32)
        return (a + b) / 2.0

    @classmethod
    def from_components(cls, trained: dict[str, Model]) -> FusionModel:
        """Fuse already trained ``lstm`` and ``stgcnn`` models (what ``hint-eval train`` does)."""
        return cls(trained[LSTMModel.name], trained[STGCNNModel.name])

    @classmethod
    def for_checks(cls) -> FusionModel:
        return cls(LSTMModel.for_checks(), STGCNNModel.for_checks())

    def eager_reference(self):
        refs = [m.eager_reference() for m in self.parts]
        if any(r is None for r in refs):
            return None
        return lambda batch: (refs[0](batch) + refs[1](batch)) / 2.0

    def to(self, device: str) -> FusionModel:
        for model in self.parts:
            model.to(device)
        return self

    def n_parameters(self) -> int:
        return sum(m.n_parameters() for m in self.parts)

    def config(self) -> dict[str, Any]:
        return {"components": {m.name: m.config() for m in self.parts}, "combination": "mean of probabilities"}

    def save(self, path: str | Path) -> None:
        folder = Path(path)
        for model in self.parts:
            model.save(folder / model.name)
        write_bytes_atomically(folder / "fusion.json", json.dumps(
            {"format_version": 1, "name": self.name, "components": [m.name for m in self.parts]}, indent=2) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> FusionModel:
        folder = Path(path)
        if not (folder / "fusion.json").is_file():
            raise ModelLoadError(f"{folder / 'fusion.json'} is missing: expected a folder written by "
                                 f"FusionModel.save(). Train it with 'hint-eval train --models fusion'.")
        return cls(LSTMModel.load(folder / LSTMModel.name), STGCNNModel.load(folder / STGCNNModel.name))

    @classmethod
    def pretrained(cls, version: str | None = None) -> FusionModel:
        """The shipped ``lstm`` and ``stgcnn`` weights of dataset ``version``."""
        return cls(LSTMModel.pretrained(version), STGCNNModel.pretrained(version))
