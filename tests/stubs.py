"""The one model stub the tests share: a plugin that predicts uniform probabilities.

Tests subclass :class:`UniformModel` to give it another name, modality or a spy, and register it
for the length of a ``with registered(cls):`` block, so no fake id outlives its test.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np

from hint_eval.api import Model


class UniformModel(Model):
    """A tiny heuristic for tests: 1/3 for every class, at every frame; nothing to fit or save."""

    name, modality, window, trainable = "uniform", "lidar", 1, False

    def fit(self, train, val=None, seed=0):
        return self

    def predict_proba(self, batch):
        return np.full((len(batch["valid"]), 3), 1 / 3)

    def save(self, path):
        pass

    @classmethod
    def load(cls, path):
        return cls()


@contextmanager
def registered(cls: type[Model], name: str | None = None) -> Iterator[type[Model]]:
    """Register ``cls`` under ``name`` (default: its own) while the block runs, then unregister it."""
    from hint_eval.models.registry import register, unregister

    key = name or cls.name
    register(key, cls)
    try:
        yield cls
    finally:
        unregister(key)
