"""The whole sensor chain for one :class:`EpisodeBatch`: LiDAR state, track flag and skeleton per noise level."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from generator.episodes import EpisodeBatch
from generator.errors import GeneratorError
from generator.sensors import noise
from generator.sensors.detection import detect_people, slot_std
from generator.sensors.estimator import estimator_draws
from generator.sensors.gait import gait
from generator.sensors.gaze import glance_frames, person_head, planned_targets
from generator.sensors.head import head_pan
from generator.sensors.lidar import leg_positions, lidar_geometry, scan_legs, window_size
from generator.sensors.skeleton import BodyMotion, behaviour_cues, observe_skeleton, wave_flags
from generator.sensors.tracker import track_people


@dataclass(frozen=True)
class Observation:
    """What the robot perceives at one noise level, for ``E`` episodes of ``T`` frames.

    Attributes:
        sigma: the noise level (m).
        lidar: (E, T, 9) float32 ``x_R, y_R, yaw_R, x_H, y_H, yaw_H, vx_H, vy_H, wz_H``.
        track_valid: (E, T) bool.
        skeleton: (E, T, 135) float32, 33 landmarks x (x, y, z, visibility) then 3 zeros.
    """

    sigma: float
    lidar: np.ndarray
    track_valid: np.ndarray
    skeleton: np.ndarray


def observe(batch: EpisodeBatch, config: dict[str, Any], sigmas: tuple[float, ...] = (0.0,)) -> list[Observation]:
    """Run the sensors on ``batch`` at every noise level in ``sigmas`` (same trajectories, paired)."""
    e, t = batch.n_episodes, batch.n_frames
    seeds = batch.seeds
    height = config["human"]["height"]
    phase0 = noise.uniforms(seeds, noise.STREAMS["gait"], ()) * 2 * np.pi
    g = gait(batch.human_speed, height, batch.rate_hz, phase0)

    geometry = lidar_geometry(config, batch.robot_pose)
    legs = leg_positions(batch.human_xy, batch.human_yaw, g, config)
    range_draws = noise.normals(seeds, noise.STREAMS["range"], (t, window_size(geometry)), np.float32)
    scan = scan_legs(geometry, legs, range_draws)
    detections = detect_people(geometry, scan)

    head_yaw, wave = _head_and_wave(batch, config)
    motion = BodyMotion(xy=batch.human_xy, yaw=batch.human_yaw, head_yaw=head_yaw, wave=wave, gait=g,
                        t=np.arange(t) / batch.rate_hz)
    # All noise levels are tracked in one pass (stacked along the episode axis).
    noisy = np.concatenate([noise.detection_noise(detections, seeds, s) for s in sigmas])
    track = track_people(noisy, config, batch.rate_hz, np.repeat(np.asarray(sigmas, float), e),
                         slot_std(config["sensors"]["tracker"]["single_leg_std"]))
    pan = None
    if config["sensors"]["camera"]["pan_follows_track"]:
        # the head follows the track of the first level (sigma 0 in every release), so the camera moves
        # the same way at every noise level and the levels stay paired
        pan = head_pan(track.state[:e, :, :2], track.valid[:e], batch.robot_pose, config, batch.rate_hz)
    jitter = np.concatenate(
        [noise.normals(seeds, noise.STREAMS["landmarks"], (1, t, 33, 3), np.float32).transpose(1, 0, 2, 3, 4)]
        + [noise.normals(seeds, noise.level_stream(s, 3), (1, t, 33, 3), np.float32).transpose(1, 0, 2, 3, 4)
           for s in sigmas])
    estimator = (estimator_draws(seeds, t, config, batch.rate_hz)
                 if config["sensors"]["camera"]["estimator"]["enabled"] else None)
    skeletons = observe_skeleton(motion, batch.robot_pose, config, height, jitter, sigmas, pan, estimator)

    out = []
    for k, (sigma, skeleton) in enumerate(zip(sigmas, skeletons, strict=True)):
        state, valid = track.state[k * e:(k + 1) * e], track.valid[k * e:(k + 1) * e]
        lidar = np.concatenate([noise.odometry(batch.robot_pose, seeds, t, config, sigma), state], -1)
        out.append(Observation(sigma=float(sigma), lidar=lidar.astype(np.float32), track_valid=valid,
                               skeleton=skeleton))
    return out


def uses_person_head(config: dict[str, Any]) -> bool:
    """Whether the config selects the 3.0 head (:mod:`generator.sensors.gaze`) over the 1.0 / 2.0 one."""
    cues = config["sensors"]["cues"]
    return bool(cues["per_person_glances"] or cues["anticipation"]["enabled"])


def _head_and_wave(batch: EpisodeBatch, config: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(E, T) head heading and wave flags of the batch's people, by the head model the config selects."""
    seeds, t, rate = batch.seeds, batch.n_frames, batch.rate_hz
    cue_draws = noise.uniforms(seeds, noise.STREAMS["cues"], (2, t)).transpose(1, 0, 2)
    phase = batch.phase.astype(np.int64)
    if not uses_person_head(config):
        return behaviour_cues(batch.human_xy, batch.human_yaw, batch.target_xy, phase, batch.robot_pose[:, None, :2],
                              config, rate, cue_draws)
    cues = config["sensors"]["cues"]
    planned = batch.target_xy
    if cues["anticipation"]["enabled"]:
        planned = planned_targets(batch.target_xy, batch.human_speed, batch.human_omega,
                                  noise.normals(seeds, noise.STREAMS["leads"], (t,)), config, rate)
    if cues["per_person_glances"]:
        glance = glance_frames(person_glance_rates(batch), noise.uniforms(seeds, noise.STREAMS["glances"], (2, t))
                               .transpose(1, 0, 2), config, rate)
    else:
        glance = np.zeros((batch.n_episodes, t), bool)
    head = person_head(batch.human_xy, batch.human_yaw, planned, glance, batch.robot_pose[:, None, :2], config, rate)
    return head, wave_flags(phase, config, rate, cue_draws[1])


def person_glance_rates(batch: EpisodeBatch) -> np.ndarray:
    """(E,) each person's rate of glances at the robot (per second), drawn by the behaviour side.

    The 3.0 world's recorder sets ``glance_rate_per_s`` on the batch (a trait of the person, like the
    preferred speed); the sensors read it and never the label.
    """
    rates = getattr(batch, "glance_rate_per_s", None)
    if rates is None:
        raise GeneratorError(
            "the config asks for glances at each person's own rate (sensors.cues.per_person_glances) but the "
            "episode batch has no glance_rate_per_s. Record the episodes with a world that draws it (3.0), or "
            "set sensors.cues.per_person_glances to false to use the rates by behaviour phase.")
    rates = np.asarray(rates, float)
    if rates.shape != (batch.n_episodes,) or not np.all(np.isfinite(rates) & (rates >= 0)):
        raise GeneratorError(f"the episode batch's glance_rate_per_s must hold one finite rate >= 0 per episode "
                             f"({batch.n_episodes}), got shape {rates.shape}. Fix the recorder that sets it.")
    return rates
