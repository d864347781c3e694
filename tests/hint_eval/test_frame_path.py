"""The whole-episode path (Model.predict_frames) equals the plain window path, for any weights of the architecture."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from hint_data.release import open_release
from hint_data.windows import load_test_inputs
from hint_eval.models.registry import create
from hint_eval.run.runner import predict_episodes

TOLERANCE = 1e-5
FRAME_MODELS = ["stgcnn", "simlpe"]


@pytest.fixture(scope="module")
def skeleton(fake_release):
    return load_test_inputs(open_release(fake_release), 0.05, ("skeleton",)).select(slice(0, 5))


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # small batches: one thread is faster (conftest.py)


def assert_same_as_windows(model, episodes) -> None:
    """The frame path against plain eager PyTorch on causal windows (the ONNX window path equals it:
    tests/hint_eval/test_batched_inference.py)."""
    e, f, fast = predict_episodes(model, episodes, frames=True)
    model.set_backend("eager")
    try:
        we, wf, plain = predict_episodes(model, episodes, batch_size=333, frames=False)
    finally:
        model.set_backend("onnx")
    assert np.array_equal(e, we) and np.array_equal(f, wf)
    assert fast.shape == (int(episodes.present.sum()), 3)
    np.testing.assert_allclose(fast, plain, atol=TOLERANCE, rtol=0)


@pytest.mark.parametrize("version", ["1.0", "2.0"])
@pytest.mark.parametrize("name", FRAME_MODELS)
def test_the_frame_path_equals_the_window_path_with_the_shipped_weights(name, version, skeleton):
    model = create(name, data_version=version)
    assert model.predict_frames(skeleton) is not None  # the fast path is really taken
    assert_same_as_windows(model, skeleton)


@pytest.mark.parametrize("name", FRAME_MODELS)
def test_the_frame_path_holds_for_other_weights_and_ragged_episodes(name, skeleton):
    model = create(name, data_version="2.0")
    generator = torch.Generator().manual_seed(7)
    with torch.no_grad():  # every weight, bias, BN statistic and edge importance moved: any trained weights
        for tensor in model.net.parameters():
            tensor.add_(0.3 * torch.randn(tensor.shape, generator=generator))
        for name, buffer in model.net.named_buffers():
            if name.endswith("running_mean"):
                buffer.add_(torch.randn(buffer.shape, generator=generator))
            elif name.endswith("running_var"):
                buffer.mul_(0.5 + 1.5 * torch.rand(buffer.shape, generator=generator))
    present = skeleton.present.copy()
    present[0, 40:] = False  # a short episode
    present[1, 3] = present[1, 17] = False  # frames missing inside an episode
    ragged = replace(skeleton, present=present, skeleton=skeleton.skeleton * present[..., None])
    assert_same_as_windows(model, ragged)
    assert_same_as_windows(model, ragged.select(slice(0, 1)))  # one short episode alone
    with_zero_start = replace(ragged, present=np.concatenate([present[:, :1] & False, present[:, 1:]], axis=1))
    assert_same_as_windows(model, with_zero_start)


def test_models_without_a_frame_path_are_fed_windows(skeleton, fake_release):
    lidar = load_test_inputs(open_release(fake_release), 0.05, ("lidar",))
    model = create("lstm", data_version="2.0")
    assert model.predict_frames(lidar) is None  # the plugin default: the runner cuts windows
    e, _, p = predict_episodes(model, lidar)
    assert p.shape == (int(lidar.present.sum()), 3) and np.array_equal(e, np.nonzero(lidar.present)[0])
    stgcnn = create("stgcnn", data_version="2.0").set_backend("eager")
    assert stgcnn.predict_frames(skeleton) is None  # the eager backend stays the plain reference


def test_check_model_catches_a_frame_path_that_differs_from_the_windows():
    from hint_eval.errors import ModelCheckError
    from hint_eval.models.checks import check_frame_path, make_context

    model = create("stgcnn", data_version="2.0")
    ctx = make_context(type(model), model=model)
    check_frame_path(ctx)  # the real one passes
    honest = model.predict_frames
    model.predict_frames = lambda episodes: np.roll(honest(episodes), 1, axis=0)  # off by one frame
    with pytest.raises(ModelCheckError, match="check_frame_path"):
        check_frame_path(ctx)
