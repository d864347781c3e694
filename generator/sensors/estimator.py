"""The errors of an RGB pose estimator that sees people across the lab (``sensors.camera.estimator``, 3.0).

1.0 and 2.0 write the exact geometry of the synthetic body plus a small jitter, with visibility 0
for a hidden landmark that keeps its exact coordinates. A pose estimator on camera images is worse,
and worse with distance (docs/dataset.md, "The 3.0 world"):

* every landmark jitters with a std that grows with the person's distance ``d`` from the camera,
  ``landmark_noise + jitter_per_m * d``;
* the whole skeleton is offset each frame by an error of std ``offset_per_m2 * d^2`` (monocular
  depth and scale errors grow with the square of the distance): a few cm at 4-5 m;
* the face is turned about the head by a yaw error of std ``head_yaw_deg_per_m * d``, correlated
  over ``head_yaw_corr_s`` (a head-pose estimate is biased for a while, not fresh every frame);
* a landmark that the body hides or that is outside the image, in a frame with a person, is guessed:
  its visibility is a low score (``occluded_visibility`` plus noise) and its position gets an extra
  error of std ``occluded_noise``. A visible landmark's score falls with depth
  (``visibility_depth_drop``) and every score gets noise (``visibility_noise``), so visibility is a
  score in [0, 1] as MediaPipe's is, not a 0/1 flag.

Every draw comes from the episode's own streams (:mod:`generator.sensors.noise`), so the errors are
the same at every noise level (paired) and the level's sigma is added on top.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from generator.sensors import noise

N_LANDMARKS = 33


@dataclass(frozen=True)
class EstimatorDraws:
    """Standard-normal draws of the estimator's errors for ``E`` episodes of ``T`` frames.

    Attributes:
        head_yaw: (E, T) a unit-variance AR(1) series (correlation time ``head_yaw_corr_s``).
        offset: (E, T, 3) the whole-skeleton offset.
        occluded: (E, T, 33, 3) the position error of guessed landmarks.
        visibility: (E, T, 33) the noise on the visibility scores.
    """

    head_yaw: np.ndarray
    offset: np.ndarray
    occluded: np.ndarray
    visibility: np.ndarray


def unit_ar1(white: np.ndarray, corr_frames: float) -> np.ndarray:
    """(E, T) stationary AR(1) series of unit variance driven by standard normals ``white`` (E, T).

    ``corr_frames`` is the correlation time in frames (0: the white draws themselves).
    """
    if corr_frames <= 0:
        return white
    rho = math.exp(-1.0 / corr_frames)
    gain = math.sqrt(1.0 - rho * rho)
    out = np.empty_like(white)
    out[:, 0] = white[:, 0]
    for f in range(1, white.shape[1]):
        out[:, f] = rho * out[:, f - 1] + gain * white[:, f]
    return out


def estimator_draws(seeds: np.ndarray, n_frames: int, config: dict[str, Any], rate_hz: int) -> EstimatorDraws:
    """The estimator's draws for episodes ``seeds``, each from the episode's own streams."""
    est = config["sensors"]["camera"]["estimator"]
    white = noise.normals(seeds, noise.STREAMS["head_error"], (n_frames,))
    return EstimatorDraws(
        head_yaw=unit_ar1(white, est["head_yaw_corr_s"] * rate_hz),
        offset=noise.normals(seeds, noise.STREAMS["pose_offset"], (n_frames, 3), np.float32),
        occluded=noise.normals(seeds, noise.STREAMS["occluded"], (n_frames, N_LANDMARKS, 3), np.float32),
        visibility=noise.normals(seeds, noise.STREAMS["visibility"], (n_frames, N_LANDMARKS), np.float32),
    )


def head_yaw_error(draws: EstimatorDraws, distance: np.ndarray, config: dict[str, Any]) -> np.ndarray:
    """(E, T) yaw error (rad) of the estimated face at the person's ``distance`` (E, T) from the camera."""
    est = config["sensors"]["camera"]["estimator"]
    return math.radians(est["head_yaw_deg_per_m"]) * distance * draws.head_yaw


def jitter_std(distance: np.ndarray, config: dict[str, Any]) -> np.ndarray:
    """(E, T) std (m) of each landmark's own jitter at ``distance``."""
    cam = config["sensors"]["camera"]
    return cam["landmark_noise"] + cam["estimator"]["jitter_per_m"] * distance


def offset_std(distance: np.ndarray, config: dict[str, Any]) -> np.ndarray:
    """(E, T) std (m) of the whole-skeleton offset at ``distance``."""
    return config["sensors"]["camera"]["estimator"]["offset_per_m2"] * distance**2


def landmark_error(draws: EstimatorDraws, jitter: np.ndarray, distance: np.ndarray, seen: np.ndarray,
                   config: dict[str, Any]) -> np.ndarray:
    """(E, T, 33, 3) float32 position error of every landmark.

    ``jitter`` (E, T, 33, 3) standard normals (the baseline jitter draws), ``seen`` (E, T, 33) the
    landmarks the camera really sees (in view and not hidden by the body); the others are guessed.
    """
    est = config["sensors"]["camera"]["estimator"]
    own = jitter_std(distance, config).astype(np.float32)[..., None, None] * jitter
    whole = offset_std(distance, config).astype(np.float32)[..., None, None] * draws.offset[..., None, :]
    guessed = np.float32(est["occluded_noise"]) * draws.occluded * (~seen)[..., None]
    return own + whole + guessed


def visibility_scores(score: np.ndarray, seen: np.ndarray, distance: np.ndarray, draws: EstimatorDraws,
                      config: dict[str, Any]) -> np.ndarray:
    """(E, T, 33) float32 visibility in [0, 1]: ``score`` (the geometric 0.55-1) falling with depth where
    ``seen``, ``occluded_visibility`` elsewhere, both with noise."""
    cam = config["sensors"]["camera"]
    est = cam["estimator"]
    fall = 1.0 - est["visibility_depth_drop"] * np.clip(distance / cam["depth_max"], 0.0, 1.0)
    mean = np.where(seen, score * fall[..., None], est["occluded_visibility"])
    return np.clip(mean + est["visibility_noise"] * draws.visibility, 0.0, 1.0).astype(np.float32)
