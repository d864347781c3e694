"""Early successful trajectories that seed SAC's replay buffer before learning.

They come from :class:`~generator.agents.scripted.ScriptedPolicy` (pursuit with a keep-out disc;
adversarial demonstrations walk around the 1.0 m clearance disc with 0.4 m margin) run with
Gaussian action noise (std 0.15) in the training environment. Only episodes that end in a goal
(arrival, completed delivery, visited waypoint; for the shared controller also a passed via point,
the end of a route leg) are kept, whole, until ``n`` transitions are collected; the last episode is
cut at ``n``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from generator.agents.scripted import ScriptedPolicy
from generator.env import LabEnv
from generator.policy_io import CONTROLLER

DEMO_NOISE = 0.15


def collect_demonstrations(intent: str, n: int, seed: int, config: dict[str, Any],
                           duration_s: float) -> dict[str, np.ndarray]:
    """``n`` transitions (obs, next_obs, action, reward, done) from successful scripted episodes."""
    env = LabEnv(None if intent == CONTROLLER else intent, config=config, mode="train", duration_s=duration_s)
    policy = ScriptedPolicy(intent, config, noise=DEMO_NOISE, seed=seed)
    keep: dict[str, list[Any]] = {"obs": [], "next_obs": [], "action": [], "reward": [], "done": []}
    count, episode, tries = 0, 0, 0
    while count < n:
        tries += 1
        if tries > 50 + 10 * n:
            raise RuntimeError(f"scripted {intent} demonstrations keep failing; check the behaviour config")
        obs, _ = env.reset(seed=seed * 1_000_003 + episode)
        episode += 1
        trace: dict[str, list[Any]] = {key: [] for key in keep}
        success = False
        while True:
            action, _ = policy.predict(obs)
            next_obs, reward, terminated, truncated, info = env.step(action)
            for key, value in zip(keep, (obs, next_obs, action, reward, terminated), strict=True):
                trace[key].append(value)
            obs = next_obs
            if terminated or truncated:
                success = bool(info["goal"]) or (intent == CONTROLLER and bool(info["via"]))
                break
        if success:
            take = min(len(trace["obs"]), n - count)
            for key in keep:
                keep[key].extend(trace[key][:take])
            count += take
    return {key: np.asarray(value) for key, value in keep.items()}
