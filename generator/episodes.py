"""The ground-truth record of simulated episodes: the interface between behaviour and sensors.

The recorder (``generator.recorder``) fills an :class:`EpisodeBatch` by stepping many episodes in
lockstep with the behaviour policies; the sensors (``generator.sensors``) and the release writer
(``generator.release``) read it. Frame ``i`` is the world state at ``t = i / rate_hz`` (frame 0
is the state right after ``reset``); ``actions[:, i]`` is the action taken at frame ``i``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from generator.errors import GeneratorError
from schemas.kit.params import OneOf, Param

INTENTS: tuple[str, ...] = ("adversarial", "collaborative", "neutral")  # label order, docs/design.md section 2

INTENT = Param("intent", OneOf(INTENTS), fix="Name one of the three intents (labels 0, 1, 2 in that order).")

# Behaviour phases recorded per frame (ground truth only, in test/truth.parquet). ``route``: walking the
# shared route before commitment (the 3.0 world; in 1.0 and 2.0 the class's phase covers the via points too).
PHASES: tuple[str, ...] = ("approach", "engaged", "deliver", "explore", "failed", "route")


def intent_label(intent: str) -> int:
    """The integer label of ``intent`` (0 adversarial, 1 collaborative, 2 neutral)."""
    return INTENTS.index(intent)


def check_intent(intent: str, caller: str = "check_intent") -> int:
    """The label of ``intent``; an unknown name raises :class:`GeneratorError` naming ``caller``, with a suggestion."""
    return INTENTS.index(INTENT.check(intent, GeneratorError, caller=caller))


@dataclass
class EpisodeBatch:
    """``E`` episodes of ``T`` frames each, recorded at ``rate_hz``.

    Attributes:
        labels: (E,) int8, the intent of each episode (index into ``INTENTS``).
        seeds: (E,) int64, the seed each episode was reset with.
        human_xy: (E, T, 2) float64, ground-truth human position in the lab frame (m).
        human_yaw: (E, T) float64, ground-truth human heading (rad).
        human_speed: (E, T) float64, forward speed (m/s), >= 0.
        human_omega: (E, T) float64, yaw rate (rad/s).
        actions: (E, T, 2) float32, the policy's (a1, a2) in [-1, 1].
        target_xy: (E, T, 2) float64, the behaviour's current target (approach point, drop-off
            or waypoint): where a person would look while walking to it.
        phase: (E, T) int8, index into ``PHASES``.
        robot_pose: (E, 3) float64, each episode's stationary robot ``x, y, yaw`` (one pose for every
            episode in 1.0 and 2.0, drawn per episode in 3.0: :mod:`generator.layout`). A (3,) pose given
            to the constructor is repeated for every episode.
        rate_hz: frames per second.
        commit_frame: (E,) int32, the frame from which the person heads for the class goal: before it
            every class walks the same shared route with the same controller, so nothing that moves the
            body depends on the class. 3.0 draws it per episode from one distribution for every class
            (``behaviours.commit``); in 2.0 it is the frame after the last shared via point, in 1.0 0 (no
            shared route). Ground truth: written only to the private ``test/truth.parquet`` (3.0).
        glance_rate_per_s: (E,) float64, the person's rate of glances at the robot (onsets per second),
            drawn per episode from a Gamma distribution (shape ``behaviours.gaze.shape``) whose mean is
            ``behaviours.<class>.glance_rate_mean``, active from spawn. The sensors read it (never the
            label); 0 in worlds without per-person rates (1.0, 2.0: glances follow the phase,
            ``sensors.cues.glance_rate_per_s``).
    """

    labels: np.ndarray
    seeds: np.ndarray
    human_xy: np.ndarray
    human_yaw: np.ndarray
    human_speed: np.ndarray
    human_omega: np.ndarray
    actions: np.ndarray
    target_xy: np.ndarray
    phase: np.ndarray
    robot_pose: np.ndarray
    rate_hz: int = 10
    commit_frame: np.ndarray | None = None
    glance_rate_per_s: np.ndarray | None = None

    def __post_init__(self) -> None:
        e = len(self.labels)
        pose = np.asarray(self.robot_pose, dtype=np.float64)
        self.robot_pose = np.tile(pose, (e, 1)) if pose.ndim == 1 else pose
        if self.robot_pose.shape != (e, 3):
            raise GeneratorError(f"EpisodeBatch.robot_pose must be (3,) or ({e}, 3), got {pose.shape}.")
        self.commit_frame = (np.zeros(e, np.int32) if self.commit_frame is None
                             else np.asarray(self.commit_frame, np.int32))
        self.glance_rate_per_s = (np.zeros(e) if self.glance_rate_per_s is None
                                  else np.asarray(self.glance_rate_per_s, np.float64))

    @property
    def n_episodes(self) -> int:
        return int(self.human_xy.shape[0])

    @property
    def n_frames(self) -> int:
        return int(self.human_xy.shape[1])

    def distance_to_robot(self) -> np.ndarray:
        """(E, T) ground-truth distance ``d_HR`` between human and robot centres (m)."""
        return np.linalg.norm(self.human_xy - self.robot_pose[:, None, :2], axis=-1)

    def select(self, index: np.ndarray | slice) -> EpisodeBatch:
        """A batch holding only the episodes ``index``."""
        return EpisodeBatch(
            labels=self.labels[index], seeds=self.seeds[index], human_xy=self.human_xy[index],
            human_yaw=self.human_yaw[index], human_speed=self.human_speed[index],
            human_omega=self.human_omega[index], actions=self.actions[index], target_xy=self.target_xy[index],
            phase=self.phase[index], robot_pose=self.robot_pose[index], rate_hz=self.rate_hz,
            commit_frame=self.commit_frame[index], glance_rate_per_s=self.glance_rate_per_s[index],
        )

    @staticmethod
    def concatenate(batches: list[EpisodeBatch]) -> EpisodeBatch:
        """Join batches recorded at the same rate, in order."""
        first = batches[0]
        return EpisodeBatch(
            **{name: np.concatenate([getattr(b, name) for b in batches]) for name in (
                "labels", "seeds", "human_xy", "human_yaw", "human_speed", "human_omega", "actions",
                "target_xy", "phase", "robot_pose", "commit_frame", "glance_rate_per_s")},
            rate_hz=first.rate_hz,
        )
