"""Scripted walkers: the demonstrations that seed SAC's replay buffer, and a stand-in policy.

:class:`ScriptedPolicy` reads only the observation (see :mod:`generator.batch`), so it can
drive the same batch a SAC policy drives. It pursues the current target and, when the straight
line to the target passes within ``keep_out`` of the robot, heads for the tangent of that disc
on the target's side instead (the adversarial demonstrations walk around the 1.0 m clearance
disc with a 0.4 m margin; the other intents only avoid bumping into the robot). The shared
controller's walker (``"controller"``) reads the keep-out radius from the observation (entry 12)
and keeps :data:`INSIDE_KEEP_OUT` inside it (the adversary's disc of 1.5 m gives 1.4 m, as above).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from generator.batch import OBS_SCALE
from generator.episodes import INTENT, INTENTS
from generator.policy_io import CONTROLLER

# Keep-out radius (m) around the robot centre per intent: clearance + margin for adversarial.
KEEP_OUT = {"adversarial": 1.4, "collaborative": 0.0, "neutral": 0.75}
INSIDE_KEEP_OUT = 0.1  # m: the shared controller's walker skirts an observed keep-out disc this far inside its edge


def keep_out_heading(target: np.ndarray, robot: np.ndarray, radius: float | np.ndarray) -> np.ndarray:
    """(E,) heading (body frame, rad) toward ``target`` (E, 2) that avoids a disc of ``radius`` (a number, or
    (E,) one per row: 0 for none) around ``robot``."""
    direct = np.arctan2(target[:, 1], target[:, 0])
    if np.all(np.asarray(radius) <= 0.0):
        return direct
    d_robot = np.linalg.norm(robot, axis=1)
    d_target = np.linalg.norm(target, axis=1)
    unit = target / np.maximum(d_target, 1e-9)[:, None]
    along = np.clip(np.sum(robot * unit, axis=1), 0.0, d_target)
    closest = np.linalg.norm(robot - along[:, None] * unit, axis=1)
    blocked = (closest < radius) & (d_robot < d_target + radius) & (np.asarray(radius) > 0.0)
    side = np.where(robot[:, 0] * target[:, 1] - robot[:, 1] * target[:, 0] >= 0.0, 1.0, -1.0)
    bearing = np.arctan2(robot[:, 1], robot[:, 0])
    outside = d_robot > radius
    beta = np.where(outside, np.arcsin(np.clip(radius / np.maximum(d_robot, 1e-9), 0.0, 1.0)), np.pi / 2 + 0.3)
    around = bearing + side * beta
    return np.where(blocked, around, direct)


class ScriptedPolicy:
    """A pursuit controller with a keep-out disc; ``predict`` has SB3's signature.

    Args:
        intent: which intent it walks for (sets the keep-out radius), or ``"controller"`` (the shared
            controller's walker: the radius comes from the observation).
        config: the sim config (speed limits).
        noise: std of Gaussian action noise (0 = deterministic); drawn from ``seed``.
        seed: seed of the noise generator.
    """

    def __init__(self, intent: str, config: dict[str, Any], noise: float = 0.0, seed: int = 0) -> None:
        if intent != CONTROLLER:
            INTENT.check(intent, ValueError, caller="ScriptedPolicy")
        self.intent = intent
        self.keep_out = KEEP_OUT.get(intent, 0.0)
        self.noise = float(noise)
        self.rng = np.random.default_rng(seed)
        self.arrival = float(config["behaviours"][intent if intent in INTENTS else "collaborative"]["arrival_radius"])

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = False) -> tuple[np.ndarray, None]:
        """Actions (E, 2) in [-1, 1] for observations (E, 12) (or one (12,) observation)."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        obs = obs.reshape(-1, obs.shape[-1])
        target = obs[:, 0:1] / OBS_SCALE * obs[:, [2, 1]]  # (forward, left) from distance and bearing
        robot = obs[:, 3:4] / OBS_SCALE * obs[:, [5, 4]]
        radius = (np.maximum(obs[:, 12] / OBS_SCALE - INSIDE_KEEP_OUT, 0.0) if self.intent == CONTROLLER
                  else self.keep_out)
        heading = keep_out_heading(target, robot, radius)
        error = np.arctan2(np.sin(heading), np.cos(heading))
        turn = np.clip(2.5 * error, -1.0, 1.0)
        distance = np.linalg.norm(target, axis=1)
        speed = np.clip(np.cos(error), 0.0, 1.0) ** 2 * np.clip(distance / 1.0, 0.3, 1.0)
        actions = np.stack([2.0 * speed - 1.0, turn], axis=1)
        if self.noise > 0.0 and not deterministic:
            actions = actions + self.rng.normal(0.0, self.noise, size=actions.shape)
        actions = np.clip(actions, -1.0, 1.0).astype(np.float32)
        return (actions[0] if single else actions), None


def scripted_policies(config: dict[str, Any], noise: float = 0.0, seed: int = 0) -> dict[str, ScriptedPolicy]:
    """One :class:`ScriptedPolicy` per intent, e.g. for ``record_episodes(..., policies=...)``."""
    return {intent: ScriptedPolicy(intent, config, noise=noise, seed=seed + k) for k, intent in enumerate(INTENTS)}
