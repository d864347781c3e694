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
    """The SAC actor MLP (Linear/ReLU layers, then the mean and log-std heads) in float64 numpy.

    Built from an SB3 model (:meth:`from_sb3`) or from the actor's float32 weights saved beside the
    policy zip (:meth:`from_arrays`; written by :func:`generator.policy_io.save_actor_weights`, read by
    :func:`generator.policy_io.load_actor`); both give the same float64
    weights, so the same actions. Being callable, it is also a policy that :func:`policy_actions` takes.
    """

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]], head: tuple[np.ndarray, np.ndarray],
                 n_actions: int) -> None:
        self.layers = layers  # (in, out) float64 weights and biases of the hidden Linear+ReLU layers
        self.head = head  # the mean and log-std heads side by side: (in, 2 * n_actions)
        self.n_actions = n_actions

    @classmethod
    def from_sb3(cls, model: Any) -> NumpyActor:
        """The actor of an SB3 SAC model."""
        return cls.from_arrays(*actor_arrays(model))

    @classmethod
    def from_arrays(cls, hidden: list[tuple[np.ndarray, np.ndarray]], mu: tuple[np.ndarray, np.ndarray],
                    log_std: tuple[np.ndarray, np.ndarray]) -> NumpyActor:
        """From the layers' float32 ``(weight (out, in), bias)`` pairs as torch stores them."""
        layers = [cls._weights(w, b) for w, b in hidden]
        w_mu, b_mu = cls._weights(*mu)
        w_ls, b_ls = cls._weights(*log_std)
        return cls(layers, (np.concatenate([w_mu, w_ls], axis=1), np.concatenate([b_mu, b_ls])), len(b_mu))

    @staticmethod
    def _weights(weight: np.ndarray, bias: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(weight).astype(np.float64).T.copy(), np.asarray(bias).astype(np.float64)  # (in, out)

    @staticmethod
    def _linear(x: np.ndarray, weight: np.ndarray, bias: np.ndarray) -> np.ndarray:
        """``bias + sum_j x[:, j] * weight[j]``, summed strictly in the order of j for every row.

        The products of STEP inputs are formed in one ufunc call into a buffer whose row 0 holds the
        running sum; ``np.add.reduce`` over that leading axis adds the rows one after another
        (elementwise, no pairwise summation: the reduced axis is not the contiguous one), so each
        output is ``((bias + p0) + p1) + ...`` exactly as the one-input-at-a-time loop computed it,
        with a few calls per layer instead of two per input.
        """
        n_in, n_out = weight.shape
        step = min(_STEP, n_in)
        buf = np.empty((step + 1, len(x), n_out))
        buf[0] = bias
        xt = x.T[:, :, None]
        for lo in range(0, n_in, step):
            n = min(step, n_in - lo)
            np.multiply(xt[lo:lo + n], weight[lo:lo + n, None, :], out=buf[1:n + 1])
            np.add.reduce(buf[:n + 1], axis=0, out=buf[0])
        return buf[0].copy()

    def __call__(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mean, log_std) of the pre-squash Gaussian for observations (E, obs_dim)."""
        h = np.asarray(obs, dtype=np.float32).astype(np.float64)
        for weight, bias in self.layers:
            h = np.maximum(self._linear(h, weight, bias), 0.0)
        out = self._linear(h, *self.head)
        mean, log_std = out[:, :self.n_actions], out[:, self.n_actions:]
        return mean, np.clip(log_std, LOG_STD_MIN, LOG_STD_MAX)


_STEP = 32  # inputs per ufunc call in NumpyActor._linear: buffers of a chunk's batch stay in the cache


def actor_arrays(model: Any) -> tuple[list[tuple[np.ndarray, np.ndarray]], tuple[np.ndarray, np.ndarray],
                                      tuple[np.ndarray, np.ndarray]]:
    """The float32 ``(weight, bias)`` pairs of an SB3 SAC actor: hidden layers, mean head, log-std head."""
    import torch

    actor = model.policy.actor
    layers = list(actor.latent_pi)
    hidden = []
    for k, layer in enumerate(layers):
        if isinstance(layer, torch.nn.Linear):
            if k + 1 >= len(layers) or not isinstance(layers[k + 1], torch.nn.ReLU):
                raise TypeError("the SAC actor must alternate Linear and ReLU layers")
            hidden.append(_tensor_pair(layer))
        elif not isinstance(layer, torch.nn.ReLU):
            raise TypeError(f"unsupported SAC actor layer {type(layer).__name__}")
    return hidden, _tensor_pair(actor.mu), _tensor_pair(actor.log_std)


def _tensor_pair(layer: Any) -> tuple[np.ndarray, np.ndarray]:
    return layer.weight.detach().cpu().numpy().copy(), layer.bias.detach().cpu().numpy().copy()


_ACTORS: dict[int, tuple[Any, NumpyActor]] = {}


def numpy_actor(policy: Any) -> NumpyActor:
    """The (cached) :class:`NumpyActor` of an SB3 SAC model."""
    cached = _ACTORS.get(id(policy))
    if cached is None or cached[0] is not policy:
        cached = (policy, NumpyActor.from_sb3(policy))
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
    if isinstance(policy, NumpyActor):
        mean, log_std = policy(obs)
    elif not is_sac(policy):
        actions, _ = policy.predict(obs, deterministic=deterministic)
        return np.clip(np.asarray(actions, dtype=np.float32).reshape(len(obs), 2), -1.0, 1.0)
    else:
        mean, log_std = numpy_actor(policy)(obs)
    if deterministic or eps is None:
        return np.tanh(mean).astype(np.float32)
    return np.tanh(mean + np.exp(log_std) * eps).astype(np.float32)
