"""Synthesize the 33 MediaPipe BlazePose landmarks of a walking person, seen by the robot's head camera.

The body is a kinematic skeleton with Boulic segment lengths (fractions of the height) whose
legs and arms swing with the gait phase of :mod:`generator.sensors.gait`. The head turns toward
where the person walks to (``target_xy``, blended with the walking direction) and glances at the
robot now and then, with onset rates that depend on the behaviour phase; while a collaborative
person is engaged it may wave. These cues come from behaviour and configuration, never from the
label. The camera (x right, y down, z forward, metres) sits on the robot's head; a landmark has
visibility 0 outside the field of view or depth range or when the body hides it; a frame where
fewer than ``min_torso_visible`` of the shoulders and hips are in view has no person: all zeros.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from generator.episodes import PHASES
from generator.sensors import gait as gm
from generator.sensors.estimator import EstimatorDraws, head_yaw_error, landmark_error, visibility_scores
from generator.sensors.gaze import relative_bearing, turn_head

N_LANDMARKS = 33
# A landmark whose visibility is above this counts as seen (MediaPipe's usual threshold). 1.0 and 2.0 write
# 0 for hidden landmarks and at least 0.55 for seen ones, so there it is the same as visibility > 0.
VISIBLE = 0.5
TORSO = (11, 12, 23, 24)
NAMES: tuple[str, ...] = (
    "nose", "left_eye_inner", "left_eye", "left_eye_outer", "right_eye_inner", "right_eye", "right_eye_outer",
    "left_ear", "right_ear", "mouth_left", "mouth_right", "left_shoulder", "right_shoulder", "left_elbow",
    "right_elbow", "left_wrist", "right_wrist", "left_pinky", "right_pinky", "left_index", "right_index",
    "left_thumb", "right_thumb", "left_hip", "right_hip", "left_knee", "right_knee", "left_ankle", "right_ankle",
    "left_heel", "right_heel", "left_foot_index", "right_foot_index",
)

# Face landmarks in the head frame (forward, left, up) for a 1.75 m person, and the yaw of each
# landmark's outward normal relative to the face direction (rad).
_FACE = {
    0: ((0.10, 0.0, 0.0), 0.0),
    1: ((0.085, 0.015, 0.03), 0.2), 2: ((0.085, 0.03, 0.03), 0.4), 3: ((0.08, 0.045, 0.03), 0.6),
    4: ((0.085, -0.015, 0.03), -0.2), 5: ((0.085, -0.03, 0.03), -0.4), 6: ((0.08, -0.045, 0.03), -0.6),
    7: ((0.0, 0.075, 0.01), math.pi / 2), 8: ((0.0, -0.075, 0.01), -math.pi / 2),
    9: ((0.09, 0.025, -0.04), 0.3), 10: ((0.09, -0.025, -0.04), -0.3),
}
# (forward, left) of the 11 face landmarks in the head frame of a 1.75 m person: what a reader of the
# skeleton fits to find the head's yaw (generator.release.head_cues)
FACE_TEMPLATE = np.array([_FACE[i][0][:2] for i in range(11)])
_LEFT_BODY = (11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31)
_RIGHT_BODY = (12, 14, 16, 18, 20, 22, 24, 26, 28, 30, 32)


@dataclass(frozen=True)
class BodyMotion:
    """Behaviour-driven inputs of the skeleton for ``E`` episodes of ``T`` frames."""

    xy: np.ndarray  # (E, T, 2) body centre on the floor, lab frame
    yaw: np.ndarray  # (E, T) torso heading
    head_yaw: np.ndarray  # (E, T) head heading (lab frame)
    wave: np.ndarray  # (E, T) bool, right-arm wave gesture
    gait: gm.Gait
    t: np.ndarray  # (T,) seconds


def _events(onset: np.ndarray, duration: int) -> np.ndarray:
    """True for ``duration`` frames after each onset (E, T)."""
    cs = np.cumsum(onset, axis=1)
    shifted = np.zeros_like(cs)
    if duration < cs.shape[1]:
        shifted[:, duration:] = cs[:, :-duration]
    return (cs - shifted) > 0


def wave_flags(phase: np.ndarray, config: dict[str, Any], rate_hz: int, uniforms: np.ndarray) -> np.ndarray:
    """(E, T) frames of the wave gesture: onsets at ``wave_rate_per_s`` while engaged; ``uniforms`` (E, T)."""
    cues = config["sensors"]["cues"]
    engaged = phase == PHASES.index("engaged")
    return _events(engaged & (uniforms < cues["wave_rate_per_s"] * (1.0 / rate_hz)),
                   max(1, round(cues["wave_duration_s"] * rate_hz))) & engaged


def behaviour_cues(human_xy: np.ndarray, human_yaw: np.ndarray, target_xy: np.ndarray, phase: np.ndarray,
                   robot_xy: np.ndarray, config: dict[str, Any], rate_hz: int, uniforms: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Head heading (E, T) and wave flags (E, T) from behaviour; ``uniforms`` (2, E, T) in [0, 1).

    The 1.0 / 2.0 head: glance onsets at a rate per behaviour phase, otherwise
    ``head_target_weight`` of the way toward the current target (:mod:`generator.sensors.gaze` has
    the 3.0 head that turns ahead of the body and glances at the person's own rate).
    """
    cues = config["sensors"]["cues"]
    dt = 1.0 / rate_hz
    rates = np.array([cues["glance_rate_per_s"].get(name, 0.0) for name in PHASES])
    glance = _events(uniforms[0] < rates[phase] * dt, max(1, round(cues["glance_duration_s"] * rate_hz)))
    wave = wave_flags(phase, config, rate_hz, uniforms[1])
    to_target = relative_bearing(target_xy, human_xy, human_yaw)
    to_robot = relative_bearing(np.broadcast_to(robot_xy, human_xy.shape), human_xy, human_yaw)
    command = np.where(glance, to_robot, cues["head_target_weight"] * to_target)
    return human_yaw + turn_head(command, config, rate_hz), wave


def body_landmarks(motion: BodyMotion, height: float) -> np.ndarray:
    """(E, T, 33, 3) lab-frame landmark positions (x, y, z up) in MediaPipe order."""
    g = motion.gait
    scale = height / 1.75
    e, t = g.phase.shape
    amp = g.amplitude
    ph = g.phase
    body = np.zeros((e, t, N_LANDMARKS, 3))  # (forward, left, up) in the torso frame

    shoulder_h = gm.SHOULDER_HEIGHT * height - (gm.LEG_LENGTH * height - gm.pelvis_height(g, height))
    hw, sw = gm.HIP_WIDTH * height / 2, gm.SHOULDER_WIDTH * height / 2
    upper, fore = gm.UPPER_ARM * height, gm.FOREARM * height

    def lift(point: np.ndarray, lateral: float) -> np.ndarray:
        """(forward, up) -> (forward, left, up)."""
        return np.stack([point[..., 0], np.full_like(point[..., 0], lateral), point[..., 1]], -1)

    for side, sign, offset in ((0, 1.0, 0.0), (1, -1.0, math.pi)):
        p = ph + offset
        hip2, knee2, ankle2 = gm.leg_joints(g, height, side)
        hip, knee, ankle = lift(hip2, sign * hw), lift(knee2, sign * hw), lift(ankle2, sign * hw)
        heel = ankle + scale * np.array([-0.05, 0.0, -0.05])
        toe = ankle + scale * np.array([0.14, 0.0, -0.06])
        shoulder = np.stack([np.zeros_like(amp), np.full_like(amp, sign * sw), shoulder_h], -1)
        swing = -0.35 * amp * np.sin(p)
        elbow_flex = 0.2 + 0.3 * amp
        elbow = shoulder + upper * np.stack([np.sin(swing), np.zeros_like(amp), -np.cos(swing)], -1)
        fa = swing + elbow_flex
        fdir = np.stack([np.sin(fa), np.zeros_like(amp), -np.cos(fa)], -1)
        if side == 1:  # right arm: the wave gesture raises it beside the head
            up = np.array([0.15, -0.55, 0.82])
            up = up / np.linalg.norm(up)
            wav = motion.wave[..., None]
            elbow = np.where(wav, shoulder + upper * up, elbow)
            sway = 0.35 * np.sin(2 * np.pi * 1.5 * motion.t)[None, :]
            wdir = np.stack([np.full_like(amp, 0.1), np.broadcast_to(-0.1 + sway, amp.shape), np.ones_like(amp)], -1)
            wdir = wdir / np.linalg.norm(wdir, axis=-1, keepdims=True)
            fdir = np.where(wav, wdir, fdir)
        wrist = elbow + fore * fdir
        hand = 0.08 * scale * fdir
        lat = np.array([0.0, sign * 0.02 * scale, 0.0])
        ids = (11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31) if side == 0 else _RIGHT_BODY
        parts = (shoulder, elbow, wrist, wrist + hand + lat, wrist + hand - 0.3 * lat, wrist + 0.5 * hand - lat,
                 hip, knee, ankle, heel, toe)
        for idx, part in zip(ids, parts, strict=True):
            body[:, :, idx] = part

    yaw = motion.yaw
    fwd = np.stack([np.cos(yaw), np.sin(yaw)], -1)
    left = np.stack([-np.sin(yaw), np.cos(yaw)], -1)
    lab = np.empty_like(body)
    lab[..., :2] = (motion.xy[:, :, None, :] + body[..., 0:1] * fwd[:, :, None, :]
                    + body[..., 1:2] * left[:, :, None, :])
    lab[..., 2] = body[..., 2]
    head_z = gm.HEAD_HEIGHT * height - 0.06 * scale - (gm.LEG_LENGTH * height - gm.pelvis_height(g, height))
    hyaw = motion.head_yaw
    hf = np.stack([np.cos(hyaw), np.sin(hyaw)], -1)
    hl = np.stack([-np.sin(hyaw), np.cos(hyaw)], -1)
    for idx, ((a, b, c), _) in _FACE.items():
        lab[:, :, idx, :2] = motion.xy + scale * (a * hf + b * hl)
        lab[:, :, idx, 2] = head_z + scale * c
    return lab


def _normal_angles() -> tuple[np.ndarray, np.ndarray]:
    """Per landmark: whether its outward normal turns with the head, and its angle to that heading."""
    uses_head = np.zeros(N_LANDMARKS, bool)
    angle = np.zeros(N_LANDMARKS)
    for idx, (_, rel) in _FACE.items():
        uses_head[idx], angle[idx] = True, rel
    angle[list(_LEFT_BODY)] = math.pi / 2
    angle[list(_RIGHT_BODY)] = -math.pi / 2
    return uses_head, angle


def observe_skeleton(motion: BodyMotion, robot_pose: np.ndarray, config: dict[str, Any], height: float,
                     jitter: np.ndarray, sigmas: tuple[float, ...], pan: np.ndarray | None = None,
                     estimator: EstimatorDraws | None = None) -> list[np.ndarray]:
    """Camera-frame landmarks, one (E, T, 135) float32 array per noise level in ``sigmas``.

    ``jitter`` (1 + len(sigmas), E, T, 33, 3) holds standard-normal draws: the first set scaled by
    the config's baseline landmark noise, one further set per noise level. ``pan`` (E, T) is the
    head's pan angle relative to the robot heading (:mod:`generator.sensors.head`); None: a fixed head.
    ``robot_pose`` (E, 3) is each episode's robot ``x, y, yaw`` (or one (3,) pose for all).
    ``estimator``: the draws of a pose estimator's errors (:mod:`generator.sensors.estimator`, 3.0);
    None: the exact geometry with the baseline jitter (1.0, 2.0).
    """
    cam = config["sensors"]["camera"]
    robot_pose = np.broadcast_to(np.asarray(robot_pose, np.float64).reshape(-1, 3), (len(motion.xy), 3))
    distance = np.hypot(motion.xy[..., 0] - robot_pose[:, None, 0], motion.xy[..., 1] - robot_pose[:, None, 1])
    shown = motion if estimator is None else replace(
        motion, head_yaw=motion.head_yaw + head_yaw_error(estimator, distance, config))
    lab = body_landmarks(shown, height).astype(np.float32)
    rel = lab[..., :2] - robot_pose[:, None, None, :2].astype(np.float32)
    if pan is None:
        yaw_r = robot_pose[:, 2].tolist()
        fwd = np.array([[math.cos(y), math.sin(y)] for y in yaw_r], np.float32).reshape(-1, 1, 1, 2)
        right = np.array([[math.sin(y), -math.cos(y)] for y in yaw_r], np.float32).reshape(-1, 1, 1, 2)
        x = rel[..., 0] * right[..., 0] + rel[..., 1] * right[..., 1]
        z = rel[..., 0] * fwd[..., 0] + rel[..., 1] * fwd[..., 1]
    else:
        yaw_c = (robot_pose[:, None, 2] + pan)[..., None]  # (E, T, 1): the camera heading of each frame
        cos_c, sin_c = np.cos(yaw_c).astype(np.float32), np.sin(yaw_c).astype(np.float32)
        x = rel[..., 0] * sin_c - rel[..., 1] * cos_c
        z = rel[..., 0] * cos_c + rel[..., 1] * sin_c
    y = np.float32(cam["height"]) - lab[..., 2]
    tan_h, tan_v = math.tan(math.radians(cam["hfov_deg"]) / 2), math.tan(math.radians(cam["vfov_deg"]) / 2)
    in_view = (z >= cam["depth_min"]) & (z <= cam["depth_max"]) & (np.abs(x) <= tan_h * z) & (np.abs(y) <= tan_v * z)
    # Self-occlusion: a landmark whose outward normal points away from the camera is hidden. With an
    # estimator the face's visibility follows the estimated head, like its landmarks: the ears' scores
    # would otherwise tell the true head's yaw exactly.
    uses_head, angle = _normal_angles()
    base_c = np.where(uses_head, np.cos(shown.head_yaw)[..., None], np.cos(motion.yaw)[..., None]).astype(np.float32)
    base_s = np.where(uses_head, np.sin(shown.head_yaw)[..., None], np.sin(motion.yaw)[..., None]).astype(np.float32)
    ca, sa = np.cos(angle).astype(np.float32), np.sin(angle).astype(np.float32)
    nx, ny = base_c * ca - base_s * sa, base_s * ca + base_c * sa
    dist = np.maximum(np.hypot(rel[..., 0], rel[..., 1]), 1e-6)
    facing = -(rel[..., 0] * nx + rel[..., 1] * ny) / dist  # cosine between the normal and the way to the camera
    threshold = np.where(np.arange(N_LANDMARKS) <= 10, 0.0, -0.5).astype(np.float32)
    seen = in_view & (facing > threshold)
    score = np.clip(0.55 + 0.45 * (facing - threshold) / (1 - threshold), 0.55, 1.0)
    # A person is detected when enough of the torso is in view; with torso_needs_visibility (2.0) the
    # torso landmarks must also be seen (not hidden by the body), so a detected frame always shows a landmark.
    torso = (seen if cam["torso_needs_visibility"] else in_view)[..., list(TORSO)]
    person = (torso.sum(-1) >= cam["min_torso_visible"]).astype(np.float32)[..., None]
    coords = np.stack([x, y, z], -1)
    if estimator is None:
        vis = np.where(seen, score, 0.0).astype(np.float32)
        base = coords + np.float32(cam["landmark_noise"]) * jitter[0]
    else:
        vis = visibility_scores(score, seen, distance, estimator, config)
        base = coords + landmark_error(estimator, jitter[0], distance, seen, config)
    outputs = []
    for k, sigma in enumerate(sigmas):
        noisy = base + np.float32(sigma) * jitter[1 + k] if sigma > 0 else base
        frame = np.zeros((*person.shape[:2], 135), np.float32)
        frame[..., :132] = np.concatenate([noisy, vis[..., None]], -1).reshape(*person.shape[:2], 132) * person
        outputs.append(frame)
    return outputs
