"""Batched, batch-independent action sampling from SB3 SAC policies (and anything with ``predict``).

Two things would make an episode's actions depend on which other episodes share its batch:
SB3's ``predict(deterministic=False)`` draws its noise from torch's global generator, and torch's
CPU matrix product rounds differently for different batch sizes (rows of a batch of 1 and of 8
differ by ~1e-8, enough to change a 60 s trajectory). Data generation therefore evaluates the
actor's MLP in float64 numpy with the contraction written as an explicit sum over the input
index (elementwise multiply-adds only, so every row is computed exactly the same way whatever
the batch), and samples ``tanh(mean + std * eps)`` with ``eps`` from each episode's own generator
(SAC's squashed-Gaussian action distribution; ``deterministic=True`` gives ``tanh(mean)``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # SB3's clip of the actor's log std


def is_sac(policy: Any) -> bool:
    """True for an SB3 SAC model (something with a squashed-Gaussian ``policy.actor``)."""
    actor = getattr(getattr(policy, "policy", None), "actor", None)
    return actor is not None and hasattr(actor, "get_action_dist_params")


class NumpyActor:
    """The SAC actor MLP (Linear/ReLU layers, then the mean and log-std heads) in float64 numpy."""

    def __init__(self, model: Any) -> None:
        import torch

        actor = model.policy.actor
        layers = list(actor.latent_pi)
        self.layers: list[tuple[np.ndarray, np.ndarray]] = []
        for k, layer in enumerate(layers):
            if isinstance(layer, torch.nn.Linear):
                if k + 1 >= len(layers) or not isinstance(layers[k + 1], torch.nn.ReLU):
                    raise TypeError("the SAC actor must alternate Linear and ReLU layers")
                self.layers.append(self._weights(layer))
            elif not isinstance(layer, torch.nn.ReLU):
                raise TypeError(f"unsupported SAC actor layer {type(layer).__name__}")
        w_mu, b_mu = self._weights(actor.mu)
        w_ls, b_ls = self._weights(actor.log_std)
        self.head = (np.concatenate([w_mu, w_ls], axis=1), np.concatenate([b_mu, b_ls]))
        self.n_actions = len(b_mu)

    @staticmethod
    def _weights(layer: Any) -> tuple[np.ndarray, np.ndarray]:
        weight = layer.weight.detach().cpu().numpy().astype(np.float64).T.copy()  # (in, out)
        return weight, layer.bias.detach().cpu().numpy().astype(np.float64)

    @staticmethod
    def _linear(x: np.ndarray, weight: np.ndarray, bias: np.ndarray) -> np.ndarray:
        out = np.broadcast_to(bias, (len(x), len(bias))).copy()
        for j in range(weight.shape[0]):  # fixed summation order, row by row independent
            out += x[:, j:j + 1] * weight[j]
        return out

    def __call__(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mean, log_std) of the pre-squash Gaussian for observations (E, obs_dim)."""
        h = np.asarray(obs, dtype=np.float32).astype(np.float64)
        for weight, bias in self.layers:
            h = np.maximum(self._linear(h, weight, bias), 0.0)
        out = self._linear(h, *self.head)
        mean, log_std = out[:, :self.n_actions], out[:, self.n_actions:]
        return mean, np.clip(log_std, LOG_STD_MIN, LOG_STD_MAX)


_ACTORS: dict[int, tuple[Any, NumpyActor]] = {}


def numpy_actor(policy: Any) -> NumpyActor:
    """The (cached) :class:`NumpyActor` of an SB3 SAC model."""
    cached = _ACTORS.get(id(policy))
    if cached is None or cached[0] is not policy:
        cached = (policy, NumpyActor(policy))
        _ACTORS[id(policy)] = cached
    return cached[1]


def policy_actions(policy: Any, obs: np.ndarray, eps: np.ndarray | None, deterministic: bool) -> np.ndarray:
    """Actions (E, 2) float32 in [-1, 1] for observations ``obs`` (E, 12).

    ``eps`` (E, 2) is the standard-normal noise of each episode for this step; it is used by SAC
    policies when ``deterministic`` is False. Other policies are called as
    ``policy.predict(obs, deterministic=deterministic)``.
    """
    if len(obs) == 0:
        return np.zeros((0, 2), dtype=np.float32)
    if not is_sac(policy):
        actions, _ = policy.predict(obs, deterministic=deterministic)
        return np.clip(np.asarray(actions, dtype=np.float32).reshape(len(obs), 2), -1.0, 1.0)
    mean, log_std = numpy_actor(policy)(obs)
    if deterministic or eps is None:
        return np.tanh(mean).astype(np.float32)
    return np.tanh(mean + np.exp(log_std) * eps).astype(np.float32)
