"""Per-class world statistics of docs/design.md section 11: wall contact and what the sensors see.

Shared by ``hint-gen agents eval`` and the data card, so both report the same definitions:

* **wall contact**: the share of frames whose body centre is within ``WALL_CONTACT_M`` (0.35 m)
  of a wall's inner face (a 0.25 m person then has at most 0.1 m to the wall);
* **detected in camera range**: among the frames whose ground-truth distance to the robot lies in
  the camera's depth range (``sensors.camera.depth_min..depth_max``), the share with a person in
  the skeleton stream (a non-zero frame);
* **valid track**: the share of all frames with ``track_valid``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

WALL_CONTACT_M = 0.35
# The bars of section 11: wall contact per class, and the largest difference between classes.
WORLD_BARS = {"wall_contact": 0.03, "detected_in_camera_range": 0.15, "valid_track": 0.10}


def wall_distance(xy: np.ndarray, config: dict[str, Any]) -> np.ndarray:
    """(...) distance (m) of body centres ``xy`` (..., 2) to the nearest wall's inner face."""
    world = config["world"]
    return np.minimum.reduce([xy[..., 0], world["lab_width"] - xy[..., 0],
                              xy[..., 1], world["lab_length"] - xy[..., 1]])


def class_shares(walls: np.ndarray, d_hr: np.ndarray, person: np.ndarray, valid: np.ndarray,
                 config: dict[str, Any]) -> dict[str, float]:
    """Wall-contact, detected-in-camera-range and valid-track shares of ``E`` episodes of ``T`` frames.

    Args:
        walls: (E, T) distance of the ground-truth body centre to the nearest wall (:func:`wall_distance`).
        d_hr: (E, T) ground-truth distance to the robot centre.
        person: (E, T) bool, the skeleton frame holds a person.
        valid: (E, T) bool, the laser track is valid.
        config: the sim config (walls, camera depth range).
    """
    cam = config["sensors"]["camera"]
    in_range = (d_hr >= cam["depth_min"]) & (d_hr <= cam["depth_max"])
    return {"wall_contact": float((walls < WALL_CONTACT_M).mean()) if walls.size else float("nan"),
            "detected_in_camera_range": float(person[in_range].mean()) if in_range.any() else float("nan"),
            "valid_track": float(valid.mean()) if valid.size else float("nan")}


def person_in_frame(skeleton: np.ndarray) -> np.ndarray:
    """(E, T) bool: the skeleton frames (E, T, 135) that hold a person (any non-zero value)."""
    return np.any(skeleton != 0, axis=-1)
