"""A Boulic-style walking gait driven by the walking speed (shared by the LiDAR legs and the skeleton).

Segment lengths are fractions of the body height ``H`` (Boulic 1990, see
``/work/shared/MEASUREMENTS.md``): leg length ``L = 0.491 H``; the relative velocity
``RV = v / L`` sets the cycle length ``1.346 sqrt(RV) L``, so the cycle frequency is
``v / cycle_length`` and the stride grows with speed. At ``H = 1.8 m`` and ``1.4 m/s`` the
cycle lasts about 1.07 s with a 1.5 m stride.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

THIGH, SHANK, UPPER_ARM, FOREARM = 0.245, 0.246, 0.188, 0.152
SHOULDER_WIDTH, HIP_WIDTH, LEG_LENGTH = 0.259, 0.191, 0.491
SHOULDER_HEIGHT, NECK_HEIGHT, HEAD_HEIGHT = 0.818, 0.87, 0.936  # fractions of H


@dataclass(frozen=True)
class Gait:
    """Per-frame gait quantities of ``E`` episodes of ``T`` frames.

    Attributes:
        phase: (E, T) gait phase in radians (left heel strike at 0).
        amplitude: (E, T) relative gait amplitude in [0, 1] (0 standing, 1 at RV = 1.6, fast walk).
        cycle_length: (E, T) metres per gait cycle at the current speed.
    """

    phase: np.ndarray
    amplitude: np.ndarray
    cycle_length: np.ndarray


def gait(speed: np.ndarray, height: float, rate_hz: int, phase0: np.ndarray) -> Gait:
    """Integrate the gait phase of walking speeds ``speed`` (E, T) m/s, starting at ``phase0`` (E,)."""
    leg = LEG_LENGTH * height
    v = np.clip(speed, 0.0, None)
    rv = v / leg
    cycle = 1.346 * np.sqrt(rv) * leg
    freq = np.divide(v, cycle, out=np.zeros_like(v), where=cycle > 1e-9)
    phase = phase0[:, None] + 2.0 * np.pi * np.cumsum(freq, axis=1) / rate_hz
    amplitude = np.clip(np.sqrt(rv / 1.6), 0.0, 1.0)
    return Gait(phase=phase, amplitude=amplitude, cycle_length=cycle)


def pelvis_height(g: Gait, height: float) -> np.ndarray:
    """(E, T) pelvis height (m): the leg length, bobbing down at twice the step frequency."""
    return LEG_LENGTH * height - 0.015 * height * g.amplitude * (1 + np.cos(2 * g.phase)) / 2


def leg_joints(g: Gait, height: float, side: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hip, knee and ankle of leg ``side`` (0 left, 1 right) as (E, T, 2) (forward, up) in the body frame.

    Hip flexion swings +-0.45 rad around a forward bias of 0.15 rad at full amplitude (as in human
    gait, where flexion reaches further than extension; the bias also keeps the midpoint of the two
    shins under the pelvis on average); the knee flexes most in the swing phase (while the hip
    flexion grows); the right leg is half a cycle behind the left; standing, both legs are straight.
    """
    p = g.phase + (0.0 if side == 0 else np.pi)
    amp = g.amplitude
    hip_flex = amp * (0.15 + 0.45 * np.sin(p))
    knee_flex = amp * (0.25 + 0.55 * np.clip(np.cos(p), 0.0, None))
    hip = np.stack([np.zeros_like(amp), pelvis_height(g, height)], -1)
    knee = hip + THIGH * height * np.stack([np.sin(hip_flex), -np.cos(hip_flex)], -1)
    shin = hip_flex - knee_flex
    ankle = knee + SHANK * height * np.stack([np.sin(shin), -np.cos(shin)], -1)
    return hip, knee, ankle


def shin_offsets(g: Gait, height: float, at: float) -> np.ndarray:
    """(E, T, 2) fore-aft offsets (m, + forward) of the left and right shin at height ``at`` above the floor.

    The point of the knee-ankle segment at that height (the ankle if the leg is shorter).
    """
    out = []
    for side in (0, 1):
        _, knee, ankle = leg_joints(g, height, side)
        span = np.maximum(knee[..., 1] - ankle[..., 1], 1e-6)
        frac = np.clip((knee[..., 1] - at) / span, 0.0, 1.0)
        out.append(knee[..., 0] + frac * (ankle[..., 0] - knee[..., 0]))
    return np.stack(out, axis=-1)
