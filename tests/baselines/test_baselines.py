"""Every registered model passes every conformance check; the baselines' own building blocks."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hint_eval.models.checks import CHECKS, make_context, synthetic_episodes
from hint_eval.models.registry import available, model_class

_CONTEXTS: dict[str, object] = {}


def _context(name, tmp_path_factory):
    if name not in _CONTEXTS:
        _CONTEXTS[name] = make_context(model_class(name), tmpdir=tmp_path_factory.mktemp(f"check-{name}"))
    return _CONTEXTS[name]


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(available()))
@pytest.mark.parametrize("check", CHECKS, ids=lambda c: c.__name__)
def test_model_passes_check(name, check, tmp_path_factory, one_torch_thread):
    check(_context(name, tmp_path_factory))


def test_checks_catch_a_model_that_peeks_at_the_batch():
    """A model normalising with batch statistics fails batch independence and causality."""
    from hint_eval.api import Model
    from hint_eval.errors import ModelCheckError
    from hint_eval.models.checks import check_batch_independence, check_causality

    class Peeker(Model):
        name, modality, window = "peeker", "lidar", 3

        def fit(self, train, val=None, seed=0):
            return self

        def predict_proba(self, batch):
            x = batch["lidar"][:, -1, 3]
            z = np.exp(np.stack([x - x.mean(), np.zeros_like(x), -(x - x.mean())], axis=1))
            return z / z.sum(axis=1, keepdims=True)

        def save(self, path):
            pass

        @classmethod
        def load(cls, path):
            return cls()

    ctx = make_context(Peeker)
    with pytest.raises(ModelCheckError, match="check_batch_independence"):
        check_batch_independence(ctx)
    with pytest.raises(ModelCheckError, match="check_causality"):
        check_causality(ctx)


def test_stgcnn_graph_is_bridged_and_partitioned():
    from baselines.stgcnn import BRIDGES, POSE_EDGES, hop_distance, spatial_partitions

    assert {j for edge in POSE_EDGES for j in edge} == set(range(33))  # every landmark is in the graph
    assert len({frozenset(edge) for edge in POSE_EDGES}) == len(POSE_EDGES)  # no edge twice
    assert np.isinf(hop_distance(POSE_EDGES)).any()  # face, mouth and body are apart without bridges
    with pytest.raises(ValueError, match="disconnected"):
        spatial_partitions(POSE_EDGES)
    a = spatial_partitions(POSE_EDGES + BRIDGES)
    assert a.shape == (3, 33, 33)
    np.testing.assert_allclose(a.sum(axis=(0, 1)), 1.0, atol=1e-6)  # A D^-1: every column sums to 1
    assert (a[1] > 0).any() and (a[2] > 0).any()
    assert a[0][0, 0] > 0 and a[1:, 0, 0].sum() == 0  # self loops only in the root set


def test_simlpe_dct_is_orthonormal_and_blocks_start_near_identity():
    from baselines.simlpe import MLPBlock, dct_matrix

    d = dct_matrix(20)
    np.testing.assert_allclose((d @ d.T).numpy(), np.eye(20), atol=1e-5)
    block = MLPBlock(20, 8)
    x = torch.randn(2, 20, 8)
    assert torch.allclose(block(x), x + block.norm.bias, atol=1e-3)


def test_geo_batch_one_path_matches_the_vectorised_rule():
    from baselines.geo import GeoModel
    from hint_data.windows import causal_windows

    geo = GeoModel(r_min=0.5, c_high=0.75, c_low=0.35)
    eps = synthetic_episodes(2, 60, seed=4)
    _, _, batch = next(causal_windows(eps, 30, ("lidar",), batch_size=10**6))
    many = geo.predict_proba(batch)
    ones = np.concatenate([geo.predict_proba({k: v[i : i + 1] for k, v in batch.items()}) for i in range(len(many))])
    np.testing.assert_allclose(many, ones)
    assert set(np.unique(many.argmax(1))) <= {0, 1, 2} and len(np.unique(many.argmax(1))) > 1


def test_geo_thresholds_are_chosen_on_val():
    from baselines.geo import GeoModel

    geo = GeoModel().fit(synthetic_episodes(2, 80, 0), synthetic_episodes(2, 80, 1))
    assert geo.training_info["selected_on"] == "val trigger frames"
    assert geo.training_info["val_accuracy"] > 0.5
    assert geo.c_low < geo.c_high


def test_geo_chooses_on_the_releases_own_spatial_triggers():
    from dataclasses import replace

    from baselines.geo import trigger_frames

    eps = synthetic_episodes(2, 150, 0)  # the collaborative people reach 1 m
    every, three = trigger_frames(eps), trigger_frames(replace(eps, spatial_triggers=(2, 3, 4, 5)))
    d = np.hypot(eps.lidar[..., 3] - eps.lidar[..., 0], eps.lidar[..., 4] - eps.lidar[..., 1])
    first_1m = [(e, int(np.argmax(d[e] <= 1))) for e in range(eps.n_episodes) if (d[e] <= 1).any()]
    assert first_1m and all(every[e, f] for e, f in first_1m)
    assert any(not three[e, f] for e, f in first_1m)  # a 1 m crossing that is no other trigger is left out
    assert (three <= every).all() and three.sum() < every.sum()


@pytest.mark.parametrize("name", ["trans", "lstm", "stgcnn", "simlpe"])
def test_fast_backends_agree_with_eager(name):
    from hint_data.windows import causal_windows

    model = model_class(name)()
    eps = synthetic_episodes(1, 40, seed=5)
    _, _, batch = next(causal_windows(eps, model.window, ("lidar", "skeleton"), batch_size=10**6))
    eager = model.eager_reference()(batch)
    for backend in ("onnx", "jit", "eager"):
        np.testing.assert_allclose(model.set_backend(backend).predict_proba(batch), eager, atol=1e-5)


def test_lstm_engagement_target_comes_from_the_state_not_the_label():
    from baselines.lstm import engagement_target

    near = torch.tensor([[3.0, 2.0, 1.57, 3.0, 3.0, 0.0, 0.0, 0.0, 0.0]])  # 1 m away, standing
    far_toward = torch.tensor([[3.0, 2.0, 1.57, 3.0, 5.0, 0.0, 0.0, -1.0, 0.0]])  # 3 m away, walking at it
    far_away = torch.tensor([[3.0, 2.0, 1.57, 3.0, 5.0, 0.0, 0.0, 1.0, 0.0]])
    assert engagement_target(torch.cat([near, far_toward, far_away]), 1.5, 0.3).tolist() == [1.0, 1.0, 0.0]


def test_baselines_are_sized_in_tens_of_thousands_of_parameters():
    for name in ["trans", "lstm", "stgcnn", "simlpe"]:
        assert 10_000 <= model_class(name)().n_parameters() <= 100_000, name
    assert model_class("geo")().n_parameters() == 0


def test_unknown_hyper_parameter_is_refused():
    with pytest.raises(ValueError, match="unknown hyper-parameter"):
        model_class("trans")(d_modle=16)


def test_noise_augmentation_keeps_padding_unseen_landmarks_and_labels():
    from baselines.training import augment

    g = torch.Generator().manual_seed(0)
    lidar = torch.ones(4, 5, 9)
    skel = torch.zeros(4, 5, 135)
    skel[:, :, 3] = 1.0  # landmark 0 visible, the others unseen (all zero)
    valid = torch.tensor([[False, True, True, True, True]] * 4)
    lidar[~valid] = 0
    batch = {"lidar": lidar, "skeleton": skel, "valid": valid, "label": torch.tensor([0, 1, 2, 0])}
    out = augment(batch, 0.1, 3.0, g)
    assert torch.equal(out["label"], batch["label"])
    assert (out["lidar"][:, 0] == 0).all()  # padding untouched
    assert not torch.equal(out["lidar"][:, 1:, 3], lidar[:, 1:, 3])  # human position noisy
    assert torch.equal(out["lidar"][..., 2], lidar[..., 2])  # yaw untouched
    assert (out["skeleton"][..., 4:] == 0).all()  # unseen landmarks stay zero
    assert not torch.equal(out["skeleton"][..., :3], skel[..., :3])
    assert augment(batch, 0.0, 3.0, g) is batch


SIX = ("geo", "trans", "lstm", "stgcnn", "simlpe", "fusion")
SHIPPED = [(name, version) for version in ("1.0", "2.0") for name in SIX]
SHIPPED.append(("hgb", "2.0"))  # hgb came after 1.0: trees for 2.0 only (docs/baselines.md)


@pytest.mark.parametrize(("name", "version"), SHIPPED)
def test_shipped_weights_load_and_conform(name, version, tmp_path):
    """The weights in baselines/weights/<version>/ load, carry their training record and pass the prediction checks."""
    from hint_eval.models.checks import (
        check_batch_independence,
        check_causality,
        check_front_padding,
        check_output_shape,
        check_snapshot_window,
    )
    from hint_eval.models.registry import create

    model = create(name, data_version=version)
    info = getattr(model, "training_info", {})
    if name != "fusion":
        assert info["data_version"] == version and "val_accuracy" in info and "config" in info
    ctx = make_context(type(model), model, tmpdir=tmp_path)
    for check in (check_output_shape, check_snapshot_window, check_batch_independence, check_causality,
                  check_front_padding):
        check(ctx)


def test_shipped_weights_are_found_by_dataset_version(tmp_path, monkeypatch):
    """baselines/weights/<version>/<model>/: a version's own folder, else a same-world sibling's, else the default's."""
    from baselines import shipped
    from hint_data.registry import DEFAULT_VERSION, versions

    assert shipped.shipped_weights("lstm", "1.0") == shipped.WEIGHTS_ROOT / "1.0" / "lstm"
    assert (shipped.WEIGHTS_ROOT / "1.0" / "lstm" / "model.pt").is_file()
    monkeypatch.setattr(shipped, "WEIGHTS_ROOT", tmp_path)
    (tmp_path / "1.0").mkdir()
    assert shipped.weights_version("an-unregistered-folder") == DEFAULT_VERSION
    siblings = [v for v, info in versions().items() if v != "1.0" and info.config == versions()["1.0"].config]
    for v in siblings:  # a registered version built from 1.0's world borrows 1.0's weights
        assert shipped.weights_version(v) == "1.0"
    others = [v for v, info in versions().items() if info.config != versions()["1.0"].config]
    for v in others:  # another world never borrows them
        assert shipped.weights_version(v) == v
    (tmp_path / "1.0" / "geo").mkdir()
    from baselines.geo import GeoModel
    from hint_eval.errors import ModelLoadError

    with pytest.raises(ModelLoadError, match="geo"):
        GeoModel.pretrained("1.0")  # the folder is there, its thresholds file is not


@pytest.mark.parametrize("name", ["trans", "lstm", "stgcnn", "simlpe"])
def test_a_window_of_its_own_is_trained_used_saved_and_loaded(name, tmp_path, one_torch_thread):
    """The ``window`` hyper-parameter: the network sees that many frames, and its weights remember it."""
    from hint_data.windows import causal_windows
    from hint_eval.models.checks import check_causality, check_front_padding, check_snapshot_window

    cls = model_class(name)
    model = cls(window=24, max_epochs=1, samples_per_epoch=256, max_seconds=30.0, batch_size=128)
    model.fit(synthetic_episodes(2, 80, seed=0), synthetic_episodes(1, 80, seed=1))
    assert model.window == 24 != cls.window and model.config()["window"] == 24
    ctx = make_context(cls, model, tmpdir=tmp_path)
    for check in (check_snapshot_window, check_causality, check_front_padding):
        check(ctx)
    keys = ("skeleton",) if cls.modality == "skeleton" else ("lidar",)
    probe = synthetic_episodes(1, 40, seed=2)
    _, _, batch = next(causal_windows(probe, 30, keys, batch_size=10**6))
    older = {k: v.copy() for k, v in batch.items()}
    for k in keys:
        older[k][:, -24] += 5.0  # the oldest frame the model sees
    assert np.abs(model.predict_proba(older) - model.predict_proba(batch)).max() > 0
    model.save(tmp_path / "w")
    loaded = cls.load(tmp_path / "w")
    assert loaded.window == 24
    np.testing.assert_allclose(loaded.predict_proba(batch), model.predict_proba(batch), atol=1e-5)
    frames = loaded.predict_frames(probe)  # the whole-episode path of stgcnn and simlpe uses it too
    if frames is not None:
        _, _, every = next(causal_windows(probe, 24, keys, batch_size=10**6))
        np.testing.assert_allclose(frames, loaded.predict_proba(every), atol=1e-5)


def test_weights_that_record_no_window_use_the_class_window():
    """The 1.0 and 2.0 weights name no window: they load with the class's, and their config stays as saved."""
    from hint_eval.models.registry import create

    for name in ("trans", "simlpe"):
        model = create(name, data_version="2.0")
        assert model.window == model_class(name).window and "window" not in model.config()


def test_a_window_longer_than_a_snapshot_is_refused():
    with pytest.raises(ValueError, match="'window' parameter of TransModel must be an integer in \\[1, 30\\]"):
        model_class("trans")(window=31)
