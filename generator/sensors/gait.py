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


def foot_offsets(g: Gait) -> np.ndarray:
    """(E, T, 2) fore-aft offsets of the left and right ankle from the pelvis (m, + forward).

    Each foot sweeps about a quarter of the cycle length either side of the pelvis, in opposite
    phase, so the midpoint of the two feet stays under the pelvis.
    """
    reach = 0.25 * g.cycle_length
    left = reach * np.sin(g.phase)
    return np.stack([left, -left], axis=-1)
