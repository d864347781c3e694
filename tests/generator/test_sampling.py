"""The numpy SAC actor: bit-identical to the one-input-at-a-time sum, batch independent, and loadable
from the shipped ``-actor.npz`` files without SB3 with the same actions as from the zip."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from generator.episodes import INTENTS
from generator.policy_io import load_actor, load_policy, policy_paths, world_policy_dir
from generator.sampling import NumpyActor, policy_actions


def reference_linear(x: np.ndarray, weight: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """The implementation 1.0 was generated with: one input column at a time, in order."""
    out = np.broadcast_to(bias, (len(x), len(bias))).copy()
    for j in range(weight.shape[0]):
        out += x[:, j:j + 1] * weight[j]
    return out


@pytest.mark.parametrize("rows", [1, 2, 7, 17, 50, 123])
@pytest.mark.parametrize("shape", [(12, 64), (64, 64), (64, 4), (33, 5), (100, 3)])
def test_linear_is_bit_identical_to_the_reference_sum(rows, shape):
    rng = np.random.default_rng(rows * 1000 + shape[0])
    for _ in range(5):
        x = rng.standard_normal((rows, shape[0])) * rng.integers(0, 2, (rows, shape[0]))  # ReLU-like zeros
        weight = rng.standard_normal(shape) * 10.0 ** rng.integers(-3, 3, shape)
        bias = rng.standard_normal(shape[1])
        assert np.array_equal(NumpyActor._linear(x, weight, bias), reference_linear(x, weight, bias))


def test_linear_rows_do_not_depend_on_the_batch():
    rng = np.random.default_rng(0)
    x, weight, bias = rng.standard_normal((40, 64)), rng.standard_normal((64, 64)), rng.standard_normal(64)
    whole = NumpyActor._linear(x, weight, bias)
    for lo, hi in ((0, 1), (3, 4), (5, 22), (39, 40)):
        assert np.array_equal(NumpyActor._linear(x[lo:hi], weight, bias), whole[lo:hi])


@pytest.fixture(scope="module")
def shipped_2_0():
    return world_policy_dir("2.0")


def test_shipped_actor_files_give_the_zip_actions(shipped_2_0):
    rng = np.random.default_rng(1)
    obs = rng.standard_normal((30, 12)).astype(np.float32)
    eps = rng.standard_normal((30, 2))
    for intent in INTENTS:
        actor = load_actor(intent, shipped_2_0)
        assert isinstance(actor, NumpyActor)
        model = load_policy(intent, shipped_2_0)
        for deterministic in (True, False):
            assert np.array_equal(policy_actions(actor, obs, eps, deterministic),
                                  policy_actions(model, obs, eps, deterministic))


def test_actor_file_of_another_zip_is_not_used(shipped_2_0, tmp_path):
    for intent in INTENTS:
        for path in policy_paths(intent, shipped_2_0).values():
            shutil.copy(path, tmp_path / path.name)
    donor = policy_paths("neutral", tmp_path)["actor"]
    shutil.copy(donor, policy_paths("adversarial", tmp_path)["actor"])  # weights of another zip
    assert load_actor("adversarial", tmp_path) is None
    assert isinstance(load_actor("neutral", tmp_path), NumpyActor)
    policy_paths("collaborative", tmp_path)["actor"].write_bytes(b"not an npz")
    assert load_actor("collaborative", tmp_path) is None
    policy_paths("neutral", tmp_path)["actor"].unlink()
    assert load_actor("neutral", tmp_path) is None


def test_replaced_zip_is_not_shadowed_by_its_old_actor_file(shipped_2_0, tmp_path):
    for path in policy_paths("neutral", shipped_2_0).values():
        shutil.copy(path, tmp_path / path.name)
    shutil.copy(policy_paths("adversarial", shipped_2_0)["zip"], policy_paths("neutral", tmp_path)["zip"])
    assert load_actor("neutral", tmp_path) is None


@pytest.mark.parametrize("keep", [0, 1, 6, 100, 0.5, -30])
def test_empty_or_truncated_actor_file_falls_back_to_the_zip(shipped_2_0, tmp_path, keep):
    # an interrupted copy or a full disk: the release build must load the zip instead of crashing
    for path in policy_paths("neutral", shipped_2_0).values():
        shutil.copy(path, tmp_path / path.name)
    actor = policy_paths("neutral", tmp_path)["actor"]
    data = actor.read_bytes()
    actor.write_bytes(data[:int(len(data) * keep) if isinstance(keep, float) else keep])
    assert load_actor("neutral", tmp_path) is None
