"""Record ground-truth episodes: many episodes stepped in lockstep with the behaviour policies.

This is the interface the sensors and the release writer call::

    batch = record_episodes(labels=np.array([0, 1, 2]), seeds=np.array([11, 12, 13]))

Every episode runs the config's ``episode.duration_s`` (600 frames at 10 Hz) whatever happens in
it (a failed adversarial delivery is recorded, not cut short). Each episode's spawn, targets,
waypoints and action noise come from its own seed, so the same ``(labels, seeds)`` give
bit-identical arrays, and an episode is the same alone or in any batch (any chunking of the
episodes gives the same data): the policies' forward passes are batched per intent but computed
row-independently (see :mod:`generator.sampling`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from generator.batch import LabBatch, episode_rngs
from generator.config import load_config
from generator.episodes import INTENTS, EpisodeBatch
from generator.errors import GeneratorError
from generator.policy_io import CONTROLLER, load_policies, policy_names
from generator.sampling import policy_actions
from schemas.kit.params import Param, Satisfies

LABELS = Param("labels", Satisfies(lambda a: bool(np.isin(np.asarray(a), np.arange(len(INTENTS))).all()),
                                   f"intent labels in 0..{len(INTENTS) - 1}", [3]), caller="record_episodes",
               fix=f"Every label is an intent's index: {', '.join(f'{k} {n}' for k, n in enumerate(INTENTS))}.")


def record_episodes(labels: np.ndarray, seeds: np.ndarray, config: dict[str, Any] | None = None,
                    policies: dict[str, Any] | None = None, deterministic: bool = False,
                    progress: bool = False) -> EpisodeBatch:
    """Simulate episodes ``labels[i]`` (0 adversarial, 1 collaborative, 2 neutral) seeded ``seeds[i]``.

    See :func:`simulate` for the arguments; this returns only the :class:`EpisodeBatch`.
    """
    return simulate(labels, seeds, config, policies, deterministic, progress)[0]


def simulate(labels: np.ndarray, seeds: np.ndarray, config: dict[str, Any] | None = None,
             policies: dict[str, Any] | None = None, deterministic: bool = False,
             progress: bool = False) -> tuple[EpisodeBatch, dict[str, np.ndarray]]:
    """Simulate episodes ``labels[i]`` (0 adversarial, 1 collaborative, 2 neutral) seeded ``seeds[i]``.

    Args:
        labels: (E,) integer labels.
        seeds: (E,) integer seeds, one per episode.
        config: validated config; default :func:`generator.config.load_config`.
        policies: intent name -> policy (an SB3 SAC model, or anything with
            ``predict(obs, deterministic=...)``); default: the shipped SAC policies
            (:func:`generator.policy_io.load_policies`). A world with one shared controller
            (``behaviours.controller: shared``) takes one policy, ``{"controller": policy}``, for every
            episode.
        deterministic: use the policies' mean actions instead of sampling (data generation samples).
        progress: show a progress bar over frames.

    Returns:
        An :class:`EpisodeBatch` with every field filled; ``actions`` are those applied (the
        engaged collaborator's hold included), and the behaviour counters per episode
        (``goals, deliveries, failures, first_goal_t, min_robot_distance, out_of_bounds``).
    """
    config = config if config is not None else load_config()
    labels = np.asarray(labels)
    seeds = np.asarray(seeds)
    if labels.ndim != 1 or seeds.shape != labels.shape:
        raise GeneratorError(f"record_episodes needs 1-D labels and seeds of the same length, got shapes "
                             f"{labels.shape} and {seeds.shape}.")
    if not LABELS.constraint.accepts(labels):
        raise GeneratorError(LABELS.message(sorted(set(labels.tolist()))))  # the distinct values: it may be long
    shared = policy_names(config) == (CONTROLLER,)
    needed = [CONTROLLER] if shared else [INTENTS[k] for k in sorted(set(labels.tolist()))]
    if policies is None:
        policies = load_policies(needed)
    missing = [name for name in needed if name not in policies]
    if missing:
        raise GeneratorError(f"no policy given for intent(s) {', '.join(missing)}; pass policies with keys "
                             f"{', '.join(needed)} or leave policies=None to load the shipped ones.")

    e = len(labels)
    batch = LabBatch(config, e, mode="record")
    frames = batch.max_steps
    obs = batch.reset(labels.astype(np.int8), seeds.astype(np.int64))
    _, noise_rngs = episode_rngs(seeds)
    eps = np.stack([rng.standard_normal((frames, 2)) for rng in noise_rngs]) if e else np.zeros((0, frames, 2))
    if shared:  # one network for every class: one batched call
        groups = [(CONTROLLER, np.arange(e))]
    else:
        groups = [(INTENTS[k], np.flatnonzero(labels == k)) for k in range(len(INTENTS))]

    human_xy = np.zeros((e, frames, 2))
    human_yaw = np.zeros((e, frames))
    human_speed = np.zeros((e, frames))
    human_omega = np.zeros((e, frames))
    actions = np.zeros((e, frames, 2), dtype=np.float32)
    target_xy = np.zeros((e, frames, 2))
    phase = np.zeros((e, frames), dtype=np.int8)

    steps = range(frames)
    if progress:
        from tqdm import tqdm

        steps = tqdm(steps, desc=f"simulating {e} episodes", unit="frame", disable=None)
    state = batch.state
    assert state is not None
    for f in steps:
        human_xy[:, f] = batch.xy
        human_yaw[:, f] = batch.yaw
        human_speed[:, f] = batch.v
        human_omega[:, f] = batch.omega
        target_xy[:, f] = state.target
        phase[:, f] = state.phase
        wanted = np.zeros((e, 2), dtype=np.float32)
        for name, index in groups:
            if len(index):
                wanted[index] = policy_actions(policies[name], obs[index], eps[index, f], deterministic)
        result = batch.step(wanted)
        actions[:, f] = result.actions
        obs = result.obs
    robot = config["robot"]
    pose = (state.layout.robot_pose if state.layout is not None
            else np.array([robot["x"], robot["y"], robot["yaw"]], dtype=np.float64))
    out = EpisodeBatch(
        labels=labels.astype(np.int8), seeds=seeds.astype(np.int64), human_xy=human_xy, human_yaw=human_yaw,
        human_speed=human_speed, human_omega=human_omega, actions=actions, target_xy=target_xy, phase=phase,
        robot_pose=pose, rate_hz=batch.rate_hz, commit_frame=state.commit_frame,
        glance_rate_per_s=state.glance_rate if len(state.glance_rate) else None,
    )
    return out, state.select(np.arange(e))
