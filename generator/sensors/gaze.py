"""Where the person's head points: it turns ahead of the body and glances at the robot (the 3.0 cues).

Head yaw reaches only the skeleton (the face landmarks); the LiDAR sees the legs, which follow the
body. Two cues that people give, each selected by the config (docs/dataset.md, "The 3.0 world"):

* **Anticipation** (``sensors.cues.anticipation``). Before a change of walking direction the head
  turns toward the next target a lead time before the body does (Grasso et al. 1996, 1998; Patla
  et al. 1999: 0.2-1 s). The synthesis knows the whole recorded trajectory, so it looks ahead in the
  sequence of targets (``target_xy``): that models the person's plan, not the label. Every change of
  target (a via point passed, the commitment to the class goal, a waypoint or drop-off reached) has a
  *body onset*, the first frame from the change on at which the body acts on it (:func:`body_onsets`):
  the change itself for a person who walks on, the end of the stop for one who pauses there. The head
  switches to the new target ``lead`` before that onset, the lead drawn per change from a lognormal
  (median ``lead_median_s``, log-sigma ``lead_log_sigma``) clipped to ``lead_min_s..lead_max_s``.
* **Glances at the robot** (``sensors.cues.per_person_glances``): onsets of a Poisson process at the
  person's own rate (the episode batch's ``glance_rate_per_s``, drawn by the behaviour side), from
  spawn on, each lasting a uniform ``glance_min_s..glance_max_s``; while a glance lasts the head turns
  toward the robot instead of its target. The rate is a trait of the person: the sensors never read
  the label.

Either way the head turns at a finite rate (a first-order lag of ``head_lag_s``) and at most
``max_head_yaw_deg`` from the torso.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

# A frame where the body acts on a new target: its yaw rate grows past ONSET_OMEGA (it turns), or its
# speed grows by more than ONSET_DV in a frame (it sets off). A stop and its deceleration do neither.
ONSET_OMEGA = 0.15  # rad/s
ONSET_DV = 0.02  # m/s per frame


def relative_bearing(point: np.ndarray, human_xy: np.ndarray, human_yaw: np.ndarray) -> np.ndarray:
    """(E, T) bearing of ``point`` (E, T, 2) seen from the person, relative to the torso, in [-pi, pi)."""
    d = point - human_xy
    ang = np.arctan2(d[..., 1], d[..., 0]) - human_yaw
    return (ang + np.pi) % (2 * np.pi) - np.pi


def turn_head(command: np.ndarray, config: dict[str, Any], rate_hz: int) -> np.ndarray:
    """(E, T) head yaw relative to the torso that follows ``command`` (E, T), clipped to the neck's range.

    The head turns at a finite rate: a first-order lag of ``sensors.cues.head_lag_s``.
    """
    cues = config["sensors"]["cues"]
    limit = math.radians(cues["max_head_yaw_deg"])
    command = np.clip(command, -limit, limit)
    alpha = 1.0 - math.exp(-1.0 / rate_hz / cues["head_lag_s"])
    head = np.empty_like(command)
    current = command[:, 0]
    for i in range(command.shape[1]):
        current = current + alpha * (command[:, i] - current)
        head[:, i] = current
    return head


def target_changes(target_xy: np.ndarray) -> list[np.ndarray]:
    """Per episode, the frames at which the recorded target differs from the frame before."""
    moved = np.any(target_xy[:, 1:] != target_xy[:, :-1], axis=-1)
    return [np.flatnonzero(row) + 1 for row in moved]


def _acting(speed: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """(E, T) frames at which the body turns harder or speeds up (frame 0: never)."""
    turn = np.abs(omega)
    out = np.zeros(speed.shape, bool)
    out[:, 1:] = (((turn[:, 1:] >= ONSET_OMEGA) & (turn[:, 1:] > turn[:, :-1]))
                  | (speed[:, 1:] > speed[:, :-1] + ONSET_DV))
    return out


def body_onsets(changes: list[np.ndarray], speed: np.ndarray, omega: np.ndarray) -> list[np.ndarray]:
    """Per episode, the frame at which the body starts acting on each change of target.

    The first frame from the change on at which the body turns harder or speeds up, and at the
    latest the next change (or the last frame). A person walking on reacts at once; a person who stops
    at a via point or a waypoint reacts when the stop ends.
    """
    acting = _acting(speed, omega)
    t = speed.shape[1]
    idx = np.where(acting, np.arange(t), t)
    following = np.minimum.accumulate(idx[:, ::-1], axis=1)[:, ::-1]  # first acting frame at or after f
    out = []
    for e, frames in enumerate(changes):
        limit = np.append(frames[1:], t - 1)
        out.append(np.minimum(following[e, frames], limit))
    return out


def turn_leads(draws: np.ndarray, config: dict[str, Any]) -> np.ndarray:
    """Lead times (s) from standard-normal ``draws``: lognormal around ``lead_median_s``, clipped."""
    ant = config["sensors"]["cues"]["anticipation"]
    lead = ant["lead_median_s"] * np.exp(ant["lead_log_sigma"] * draws)
    return np.clip(lead, ant["lead_min_s"], ant["lead_max_s"])


def planned_targets(target_xy: np.ndarray, speed: np.ndarray, omega: np.ndarray, lead_draws: np.ndarray,
                    config: dict[str, Any], rate_hz: int) -> np.ndarray:
    """(E, T, 2) where the head is headed: each recorded target from a drawn lead before the body acts on it.

    ``lead_draws`` (E, T) are standard normals; the k-th change of target of an episode uses its k-th.
    Switch frames never go backwards, so a target that the lead would make the head skip is skipped.
    """
    e, t, _ = target_xy.shape
    leads = np.rint(turn_leads(lead_draws, config) * rate_hz).astype(np.int64)
    changes = target_changes(target_xy)
    onsets = body_onsets(changes, speed, omega)
    planned = np.empty_like(target_xy)
    for i in range(e):
        switch = np.maximum.accumulate(np.maximum(onsets[i] - leads[i, : len(onsets[i])], 0)) if len(onsets[i]) else []
        segment = np.searchsorted(np.asarray(switch), np.arange(t), side="right")  # changes switched to so far
        sources = np.concatenate([[0], changes[i]])  # the frame whose target each segment heads for
        planned[i] = target_xy[i, sources[segment]]
    return planned


def glance_frames(rate_per_s: np.ndarray, uniforms: np.ndarray, config: dict[str, Any], rate_hz: int) -> np.ndarray:
    """(E, T) frames during a glance at the robot: Poisson onsets at ``rate_per_s`` (E,) per second.

    ``uniforms`` (2, E, T) in [0, 1): the first decides the onsets (probability ``1 - exp(-rate dt)``
    per frame), the second the duration of a glance starting there (uniform ``glance_min_s..max_s``).
    """
    cues = config["sensors"]["cues"]
    p = 1.0 - np.exp(-np.asarray(rate_per_s, float)[:, None] / rate_hz)
    onset = uniforms[0] < p
    length = np.maximum(1, np.rint((cues["glance_min_s"] + (cues["glance_max_s"] - cues["glance_min_s"])
                                    * uniforms[1]) * rate_hz)).astype(np.int64)
    e, t = onset.shape
    active = np.zeros((e, t), bool)
    until = np.zeros(e, np.int64)
    for f in range(t):
        until = np.where(onset[:, f], np.maximum(until, f + length[:, f]), until)
        active[:, f] = f < until
    return active


def person_head(human_xy: np.ndarray, human_yaw: np.ndarray, planned_xy: np.ndarray, glance: np.ndarray,
                robot_xy: np.ndarray, config: dict[str, Any], rate_hz: int) -> np.ndarray:
    """(E, T) head heading (lab frame) toward ``planned_xy``, or toward the robot during a ``glance``.

    The head points ``head_target_weight`` of the way from the walking direction to the planned
    target, less as the person nears that target (within ``near_target_m`` it turns back toward the
    walking direction: nobody looks at their feet on arrival or during a stop there).
    """
    cues = config["sensors"]["cues"]
    near = cues["anticipation"]["near_target_m"]
    dist = np.linalg.norm(planned_xy - human_xy, axis=-1)
    weight = cues["head_target_weight"] * (np.clip(dist / near, 0.0, 1.0) if near > 0 else 1.0)
    command = weight * relative_bearing(planned_xy, human_xy, human_yaw)
    to_robot = relative_bearing(np.broadcast_to(robot_xy, human_xy.shape), human_xy, human_yaw)
    command = np.where(glance, to_robot, command)
    return human_yaw + turn_head(command, config, rate_hz)
