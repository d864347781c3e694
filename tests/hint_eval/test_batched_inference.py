"""The runner's batched predictions (whole-episode path where a model has one) equal the batch-1 path (the latency
path) for every shipped baseline."""

from __future__ import annotations

import numpy as np
import pytest

from hint_data.release import open_release
from hint_data.windows import causal_windows, load_test_inputs
from hint_eval.api import batch_keys
from hint_eval.models.latency import one_window
from hint_eval.models.registry import create
from hint_eval.run.runner import predict_episodes

NAMES = ["geo", "trans", "lstm", "stgcnn", "simlpe", "fusion"]
TOLERANCE = 1e-5  # float32 kernels may sum in another order at another batch size


@pytest.fixture(scope="module")
def episodes(fake_release):
    return {m: load_test_inputs(open_release(fake_release), 0.05, keys)
            for m, keys in (("lidar", ("lidar",)), ("skeleton", ("skeleton",)), ("both", ("lidar", "skeleton")))}


@pytest.mark.parametrize("name", NAMES)
def test_batched_predictions_equal_batch_one(name, episodes):
    model = create(name, data_version="1.0")  # the shipped weights
    eps = episodes[model.modality]
    e, f, batched = predict_episodes(model, eps, batch_size=512)
    assert batched.shape == (int(eps.present.sum()), 3)
    keys = tuple(k for k in batch_keys(model.modality) if k != "valid")
    rng = np.random.default_rng(0)
    windows = next(causal_windows(eps, model.window, keys, batch_size=4096))
    we, wf, batch = windows
    picked = rng.choice(len(we), size=min(40, len(we)), replace=False)
    picked = np.concatenate([picked, np.flatnonzero(wf < model.window)[:5]])  # front-padded windows too
    lookup = {(int(a), int(b)): i for i, (a, b) in enumerate(zip(e, f, strict=True))}
    for i in picked:
        single = np.asarray(model.predict_proba(one_window(batch, int(i))), np.float64)
        row = batched[lookup[(int(we[i]), int(wf[i]))]]
        np.testing.assert_allclose(single[0], row, atol=TOLERANCE, err_msg=f"{name} window {i}")


@pytest.mark.parametrize("name", ["trans", "stgcnn"])
def test_the_batch_size_does_not_change_predictions(name, episodes):
    model = create(name, data_version="1.0")
    eps = episodes[model.modality]
    _, _, big = predict_episodes(model, eps, batch_size=2048, frames=False)  # the window path
    _, _, odd = predict_episodes(model, eps, batch_size=37, frames=False)
    np.testing.assert_allclose(big, odd, atol=TOLERANCE)
