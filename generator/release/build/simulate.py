"""Simulate a release's episodes in fixed chunks, in parallel worker processes or Ray tasks.

Chunks hold up to ``CHUNK`` episodes of one split; they are the same whatever the
number of workers, and every random draw depends only on an episode's seed, so the output does
not depend on ``--workers``. Each chunk is recorded with the behaviour policies (batched across
its episodes) and observed by the sensors at the split's noise levels.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import schemas
from generator.episodes import EpisodeBatch
from generator.release.build.triggers import SPATIAL, find_triggers, snapshot_bytes
from generator.release.versions import episode_seed, test_episode_id, train_episode_id
from generator.sensors.pipeline import observe
from generator.world_stats import wall_distance
from schemas.kit.sha256 import sha256_bytes

LAYOUT = schemas.layout()
LABELS: tuple[str, ...] = tuple(LAYOUT["labels"])
FILES = LAYOUT["files"]

CHUNK = 50
Recorder = Callable[..., EpisodeBatch]


@dataclass(frozen=True)
class Chunk:
    """Episodes ``ks`` (index within their class) of classes ``labels`` in ``split`` of release ``version``."""

    split: str
    labels: tuple[int, ...]
    ks: tuple[int, ...]
    seeds: tuple[int, ...]
    sigmas: tuple[float, ...]
    version: str
    base_seed: int
    id_key: bytes | None = field(default=None, repr=False)  # None: 1.0's recipe ids; in memory only
    spatial: tuple[int, ...] = SPATIAL  # the release's spatial trigger distances (its preset's)

    @property
    def episode_ids(self) -> list[str]:
        """The episodes' ids (opaque for the test set)."""
        if self.split == "test":
            return [test_episode_id(self.version, self.base_seed, lab, k, self.id_key)
                    for lab, k in zip(self.labels, self.ks, strict=True)]
        return [train_episode_id(LABELS[lab], k) for lab, k in zip(self.labels, self.ks, strict=True)]


def make_chunks(version: str, base_seed: int, split: str, per_class: int, sigmas: tuple[float, ...],
                id_key: bytes | None = None, spatial: tuple[int, ...] = SPATIAL) -> list[Chunk]:
    """The chunks of one split: its episodes in class order, in runs of ``CHUNK`` (classes may share a chunk)."""
    episodes = [(label, k) for label in range(3) for k in range(per_class)]
    chunks = []
    for lo in range(0, len(episodes), CHUNK):
        run = episodes[lo: lo + CHUNK]
        labels, ks = tuple(e[0] for e in run), tuple(e[1] for e in run)
        seeds = tuple(episode_seed(base_seed, split, lab, k) for lab, k in run)
        chunks.append(Chunk(split, labels, ks, seeds, sigmas, version, base_seed, id_key, spatial))
    return chunks


_POLICIES: dict[str, dict[str, Any]] = {}  # world -> intent -> loaded policy (one load per process)


def shipped_recorder(labels: np.ndarray, seeds: np.ndarray, config: dict[str, Any] | None = None,
                     world: str = "default", **kwargs: Any) -> EpisodeBatch:
    """:func:`generator.recorder.record_episodes` with the shipped SAC policies of ``world``, loaded once per process.

    Data generation samples the policies' actions (``deterministic=False``), the sampling the
    behaviour bars are measured with.
    """
    from generator.recorder import record_episodes

    preload_policies(world)
    kwargs.pop("policies", None)
    return record_episodes(labels, seeds, config=config, policies=_POLICIES[world], **kwargs)


def behaviour_source(recorder: Recorder | None, world: str = "default") -> dict[str, Any]:
    """What drove the episodes, for the manifest: the shipped policies' sha256, or the custom recorder's name."""
    if recorder is None:
        from generator.policy_io import policy_paths, world_policy_dir, world_policy_names
        from schemas.kit.sha256 import sha256_file

        folder = world_policy_dir(world)
        return {"recorder": "generator.recorder.record_episodes", "sampling": "stochastic",
                "policies": {i: sha256_file(policy_paths(i, folder)["zip"]) for i in world_policy_names(world)}}
    func = getattr(recorder, "func", recorder)  # functools.partial
    name = f"{getattr(func, '__module__', '?')}.{getattr(func, '__qualname__', type(func).__name__)}"
    policies = getattr(recorder, "keywords", {}).get("policies")
    out: dict[str, Any] = {"recorder": name}
    if policies is not None:
        out["policies"] = {k: type(v).__name__ for k, v in sorted(policies.items())}
    return out


def preload_policies(world: str = "default") -> int | None:
    """Load the shipped policies of ``world`` into this process (once); return torch's previous thread
    count when torch is loaded (it is then set to one thread), else None.

    Called in the parent before the workers fork, so that they share the loaded actors. Each intent's
    actor comes from its ``-actor.npz`` when that was taken from the zip the sidecar names (no torch or
    stable-baselines3 import, which cost seconds per build), else from the SB3 zip; both give the same
    actions (see :class:`generator.sampling.NumpyActor`).
    """
    from generator.policy_io import load_actor, load_policy, world_policy_dir, world_policy_names

    if world not in _POLICIES:
        folder = world_policy_dir(world)
        _POLICIES[world] = {name: load_actor(name, folder) or load_policy(name, folder)
                            for name in world_policy_names(world)}
    if "torch" not in sys.modules:
        return None
    torch = sys.modules["torch"]
    previous = torch.get_num_threads()
    torch.set_num_threads(1)  # one thread per process: the workers already use every core
    return previous


def check_shipped_policies(world: str = "default") -> None:
    """Refuse early (before any worker starts) when a shipped policy file of ``world`` is missing."""
    from generator.errors import PolicyError
    from generator.policy_io import policy_paths, world_policy_dir, world_policy_names

    folder = world_policy_dir(world)
    missing = [str(policy_paths(i, folder)["zip"]) for i in world_policy_names(world)
               if not policy_paths(i, folder)["zip"].is_file()]
    if missing:
        raise PolicyError(f"the shipped behaviour policies of world {world!r} are missing ({', '.join(missing)}). "
                          f"Expected the trained SAC zip files in {folder}. Restore them from git or train them "
                          f"with 'hint-gen agents train --world {world}'.")


def episode_source(recorder: Recorder | None, world: str = "default") -> Callable[..., EpisodeBatch]:
    """``(labels, seeds, config) -> EpisodeBatch``: the episodes a release is made of (the shipped policies of
    ``world``, or ``recorder``), sampled as data generation samples them. The audit simulates the world again
    through it (its ground truth for the commitment probe, the validation episodes)."""
    def source(labels: np.ndarray, seeds: np.ndarray, config: dict[str, Any]) -> EpisodeBatch:
        if recorder is None:
            return shipped_recorder(labels, seeds, config=config, world=world, deterministic=False, progress=False)
        return recorder(labels, seeds, config=config, deterministic=False, progress=False)

    return source


def run_chunk(chunk: Chunk, recorder: Recorder | None, config: dict[str, Any], world: str = "default"
              ) -> dict[str, Any]:
    """Record and observe one chunk; return plain arrays (picklable, compact dtypes)."""
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)
    labels = np.array(chunk.labels, np.int8)
    seeds = np.array(chunk.seeds, np.int64)
    batch = episode_source(recorder, world)(labels, seeds, config)
    observations = observe(batch, config, chunk.sigmas)
    snapshots = _snapshots(chunk, batch, observations) if chunk.split == "test" else []
    return {
        "snapshots": snapshots,
        "chunk": chunk,
        "robot_pose": batch.robot_pose, "rate_hz": batch.rate_hz,
        "human_xy": batch.human_xy.astype(np.float64), "human_yaw": batch.human_yaw.astype(np.float64),
        "human_speed": batch.human_speed.astype(np.float32), "phase": batch.phase.astype(np.int8),
        "d_hr": batch.distance_to_robot(),
        # a world with an explicit commitment time (3.0) writes it to the truth table
        "commit_frame": batch.commit_frame.copy() if config["behaviours"]["commit"]["mode"] == "time" else None,
        "wall_distance": wall_distance(batch.human_xy, config).astype(np.float32),  # for the data card
        "actions": np.ascontiguousarray(batch.actions.astype(np.float32).transpose(2, 0, 1)),
        # column-major (C, E, T): the transposition for the Parquet columns happens here, in parallel
        "obs": [{"sigma": o.sigma, "lidar": np.ascontiguousarray(o.lidar.transpose(2, 0, 1)), "valid": o.track_valid,
                 "skeleton": np.ascontiguousarray(o.skeleton.transpose(2, 0, 1))} for o in observations],
    }


def _snapshots(chunk: Chunk, batch: EpisodeBatch, observations: list[Any]) -> list[tuple[str, bytes, str]]:
    """Every snapshot file of a test chunk, made here in the worker: (relative path, bytes, sha256)."""
    triggers = find_triggers(chunk.episode_ids, batch.labels, batch.distance_to_robot(), batch.rate_hz,
                             chunk.spatial)
    out = []
    for o in observations:
        for trig in triggers:
            data = snapshot_bytes(trig, o.lidar[trig.episode], o.skeleton[trig.episode], o.sigma, chunk.version,
                                  batch.rate_hz)
            path = FILES["snapshot"].format(noise=o.sigma, trigger_type=trig.trigger_type, snapshot_id=trig.snapshot_id)
            out.append((path, data, sha256_bytes(data)))
    return out


def window_size(slots: int) -> int:
    """How many chunks may be submitted and not yet consumed: two per slot keeps every slot busy while the
    parent writes, and bounds the results waiting in memory whatever the release's size."""
    return 2 * max(1, slots)
