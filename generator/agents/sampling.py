"""Batched, per-episode-seeded action sampling from SB3 SAC policies (and anything with ``predict``).

SB3's ``predict(deterministic=False)`` draws its noise from torch's global generator, so an
episode's actions would depend on which other episodes share the batch. Data generation
therefore computes the actor's squashed-Gaussian parameters for the whole batch in one forward
pass and samples ``tanh(mean + std * eps)`` with ``eps`` from each episode's own generator
(exactly SAC's action distribution; ``deterministic=True`` uses ``tanh(mean)``, like SB3).
"""

from __future__ import annotations

from typing import Any

import numpy as np


def is_sac(policy: Any) -> bool:
    """True for an SB3 SAC model (something with a squashed-Gaussian ``policy.actor``)."""
    actor = getattr(getattr(policy, "policy", None), "actor", None)
    return actor is not None and hasattr(actor, "get_action_dist_params")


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
    import torch

    actor = policy.policy.actor
    with torch.no_grad():
        tensor = torch.as_tensor(np.asarray(obs, dtype=np.float32), device=actor.device)
        mean, log_std, _ = actor.get_action_dist_params(tensor)
        mean = mean.cpu().numpy().astype(np.float64)
        std = np.exp(log_std.cpu().numpy().astype(np.float64))
    if deterministic or eps is None:
        return np.tanh(mean).astype(np.float32)
    return np.tanh(mean + std * eps).astype(np.float32)
