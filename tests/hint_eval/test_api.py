"""The plugin interface helpers, causal windows and the sliding-window torch dataset."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hint_data.release import open_release
from hint_data.torch_data import WindowDataset
from hint_data.windows import Episodes, causal_windows, episodes_from_tables, load_split, load_test_inputs
from hint_eval.api import Model, batch_keys, last_frames, validate_model_class
from hint_eval.errors import EvalError
from hint_eval.models.latency import measure
from hint_eval.models.train import train_models


def _episodes(lengths=(5, 3), features=2) -> Episodes:
    n, t = len(lengths), max(lengths)
    present = np.zeros((n, t), bool)
    lidar = np.zeros((n, t, 9), np.float32)
    for e, length in enumerate(lengths):
        present[e, :length] = True
        lidar[e, :length, 0] = 100 * e + np.arange(length) + 1  # frame number + 1, 0 is padding
    return Episodes(np.array([f"e{i}" for i in range(n)]), lidar, None, present, np.arange(n))


def test_causal_windows_end_at_each_frame_and_pad_in_front():
    eps = _episodes()
    rows = list(causal_windows(eps, 3, ("lidar",), batch_size=4))
    e = np.concatenate([r[0] for r in rows])
    f = np.concatenate([r[1] for r in rows])
    lidar = np.concatenate([r[2]["lidar"] for r in rows])
    valid = np.concatenate([r[2]["valid"] for r in rows])
    assert len(e) == 8  # only present frames
    assert [len(r[0]) for r in rows] == [4, 4]
    for i in range(len(e)):
        expected = [100 * e[i] + k + 1 if k >= 0 else 0 for k in range(f[i] - 2, f[i] + 1)]
        assert lidar[i, :, 0].tolist() == expected
        assert valid[i].tolist() == [k >= 0 for k in range(f[i] - 2, f[i] + 1)]


def test_causal_windows_refuse_a_modality_that_was_not_loaded():
    with pytest.raises(ValueError, match="skeleton"):
        next(causal_windows(_episodes(), 3, ("skeleton",)))


def test_episodes_from_tables_places_rows_by_frame_whatever_their_order(fake_release):
    release = open_release(fake_release)
    lidar = release.read_numpy_table("train_lidar")
    shuffled = lidar.sample(frac=1.0, random_state=0)
    a, b = episodes_from_tables(lidar, None), episodes_from_tables(shuffled, None)
    order = [list(b.episode_id).index(x) for x in a.episode_id]
    np.testing.assert_array_equal(a.lidar, b.lidar[order])
    np.testing.assert_array_equal(a.label, b.label[order])


def test_load_split_and_test_inputs(fake_release):
    release = open_release(fake_release)
    train, val = load_split(release, "train"), load_split(release, "val")
    assert train.n_episodes == 9 and val.n_episodes == 3
    assert set(train.episode_id).isdisjoint(val.episode_id)
    assert sorted(set(train.label.tolist())) == [0, 1, 2]
    test = load_test_inputs(release, 0.05, ("lidar",))
    assert test.label is None and test.skeleton is None and test.lidar.shape == (12, 200, 9)
    with pytest.raises(ValueError, match="split"):
        load_split(release, "dev")


def test_window_dataset_gathers_the_same_windows_as_causal_windows():
    eps = Episodes(np.array(["a", "b"]), np.random.default_rng(0).normal(size=(2, 6, 9)).astype(np.float32),
                   np.random.default_rng(1).normal(size=(2, 6, 135)).astype(np.float32),
                   np.array([[True] * 6, [True] * 4 + [False] * 2]), np.array([0, 2]))
    ds = WindowDataset(eps, 4, stride=1, modality="both", future=2)
    assert len(ds) == 10
    item = ds.gather(torch.arange(len(ds)))
    _, _, ref = next(causal_windows(eps, 4, ("lidar", "skeleton"), batch_size=100))
    np.testing.assert_allclose(item["lidar"].numpy(), ref["lidar"])
    np.testing.assert_allclose(item["skeleton"].numpy(), ref["skeleton"])
    np.testing.assert_array_equal(item["valid"].numpy(), ref["valid"])
    assert item["label"].tolist() == [0] * 6 + [2] * 4
    # frame 5 of episode a: no future frames exist; frame 1 of episode b: frames 2, 3 exist
    assert item["future_valid"][5].tolist() == [False, False]
    assert item["future_valid"][7].tolist() == [True, True]
    np.testing.assert_allclose(item["future"][7].numpy(), eps.skeleton[1, 2:4])
    strided = WindowDataset(eps, 4, stride=2, modality="lidar")
    assert strided.f.tolist() == [0, 2, 4, 0, 2]
    single = ds[3]
    assert single["lidar"].shape == (4, 9)


def test_last_frames_cuts_or_pads_in_front():
    batch = {"lidar": np.ones((2, 5, 9), np.float32), "valid": np.ones((2, 5), bool)}
    cut = last_frames(batch, 3)
    assert cut["lidar"].shape == (2, 3, 9)
    padded = last_frames(batch, 7)
    assert padded["valid"][0].tolist() == [False, False] + [True] * 5
    assert padded["lidar"][:, :2].sum() == 0


def test_batch_keys():
    assert batch_keys("lidar") == ("lidar", "valid")
    assert batch_keys("both") == ("lidar", "skeleton", "valid")


def test_validate_model_class_names_every_problem():
    class Bad(Model):
        name = ""
        modality = "radar"
        window = 0

    with pytest.raises(TypeError) as err:
        validate_model_class(Bad)
    text = str(err.value)
    assert "'name'" in text and "'modality'" in text and "'window'" in text and "predict_proba" in text
    with pytest.raises(TypeError, match="subclass"):
        validate_model_class(dict)


class _CpuOnly(Model):
    name = "cpu-only"
    modality = "lidar"
    window = 1

    def fit(self, train, val=None, seed=0):
        return self

    def predict_proba(self, batch):
        return np.full((len(batch["valid"]), 3), 1 / 3)

    def save(self, path):
        pass

    def load(self, path):
        return self


@pytest.mark.parametrize(
    ("call", "error", "start"),
    [
        (lambda: _CpuOnly().to("gpu"), ValueError, "The 'device' parameter of _CpuOnly.to must be one of 'cpu'. "
                                                   "Got 'gpu' instead."),
        (lambda: measure(_CpuOnly(), {}, device="tpu"),
         ValueError, "The 'device' parameter of measure must be one of 'cpu', 'gpu'. Got 'tpu' instead."),
        (lambda: train_models([], data="nowhere"),
         EvalError, "The 'names' parameter of train_models must be a non-empty list of model names. Got [] instead."),
    ],
    ids=["model-to", "latency-device", "train-names"],
)
def test_bad_arguments_get_the_house_message(call, error, start):
    with pytest.raises(error) as err:
        call()
    assert str(err.value).startswith(start)
