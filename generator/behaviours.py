"""Behaviour rules of the three intents: targets, rewards, phases and goal re-targeting.

Everything here is vectorized over the ``E`` episodes of a batch (see :mod:`generator.batch`),
and each episode draws its random choices (first drop-off, neutral waypoints) from its own
generator, so an episode never depends on which others share its batch.

Rules (DESIGN.md section 3; the numbers live in ``sim_params.yaml``):

* **collaborative** walks to the approach point ``approach_offset`` in front of the robot
  (phase ``approach``). On arrival (within ``arrival_radius``) it is ``engaged``: in continuing
  mode it stops and turns to face the robot (the hold controller of :func:`engaged_actions`)
  and stays engaged while within ``engaged_radius`` of the robot; pushed farther away it goes
  back to ``approach``.
* **adversarial** delivers to the drop-off zones behind the robot (phase ``deliver``), the
  first chosen at random, then alternating. Coming within ``clearance`` of the robot fails the
  current delivery (-100 once, phase ``failed`` until that drop-off is reached, which then
  counts as no delivery).
* **neutral** explores random waypoints (phase ``explore``), each at least ``_MIN_LEG`` m from
  the person and clear of the robot, drawn inside ``waypoint_margin`` of the walls.

Reward per 0.1 s control step: ``5 * progress - 2 * |omega| * dt`` (collaborative, adversarial;
``progress`` = decrease of the distance to the current target), ``5 * progress - 2 * (|v| +
|omega|) * dt`` for neutral (the paper's ``-2(|v| + |omega|)`` alone teaches standing still, so
neutral also earns progress toward its waypoint: a documented deviation), +100 per goal reached
(arrival, completed delivery, visited waypoint), -100 for a failed delivery or for leaving the lab.
Adversaries also pay ``margin_penalty * clip((clearance + margin - d) / margin, 0, 1)`` per step
at distance ``d`` from the robot (a shaping term that keeps them off the edge of the clearance
disc; a documented addition to the paper's reward).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from generator.episodes import INTENTS, PHASES

ADV, COL, NEU = (INTENTS.index(name) for name in ("adversarial", "collaborative", "neutral"))
P_APPROACH, P_ENGAGED, P_DELIVER, P_EXPLORE, P_FAILED = (PHASES.index(name) for name in PHASES)

PROGRESS_GAIN = 5.0
TURN_COST = 2.0
GOAL_BONUS = 100.0
FAIL_PENALTY = -100.0
_MIN_LEG = 1.5  # m: a new neutral waypoint is at least this far from the person
_WAYPOINT_TRIES = 64


def approach_point(config: dict[str, Any]) -> np.ndarray:
    """(2,) the collaborative target: ``approach_offset`` in front of the robot."""
    robot = config["robot"]
    offset = config["behaviours"]["collaborative"]["approach_offset"]
    return np.array([robot["x"] + offset * np.cos(robot["yaw"]), robot["y"] + offset * np.sin(robot["yaw"])])


def dropoffs(config: dict[str, Any]) -> np.ndarray:
    """(k, 2) the adversarial drop-off zone centres, in alternation order."""
    return np.asarray(config["behaviours"]["adversarial"]["dropoffs"], dtype=np.float64)


def arrival_radii(config: dict[str, Any]) -> np.ndarray:
    """(3,) arrival radius per label (index by ``labels``)."""
    beh = config["behaviours"]
    return np.array([beh[name]["arrival_radius"] for name in INTENTS], dtype=np.float64)


def sample_waypoint(rng: np.random.Generator, config: dict[str, Any], here: np.ndarray) -> np.ndarray:
    """A neutral waypoint: inside the wall margin, clear of the robot, at least ``_MIN_LEG`` from ``here``."""
    world, robot = config["world"], config["robot"]
    margin = config["behaviours"]["neutral"]["waypoint_margin"]
    keep_out = robot["radius"] + config["human"]["radius"] + 0.5
    centre = np.array([robot["x"], robot["y"]])
    point = here
    for _ in range(_WAYPOINT_TRIES):
        point = np.array([rng.uniform(margin, world["lab_width"] - margin),
                          rng.uniform(margin, world["lab_length"] - margin)])
        if np.linalg.norm(point - centre) > keep_out and np.linalg.norm(point - here) >= _MIN_LEG:
            return point
    return point


@dataclass
class BehaviourState:
    """Per-episode behaviour bookkeeping for a batch (all arrays have leading size ``E``)."""

    labels: np.ndarray
    target: np.ndarray
    phase: np.ndarray
    dropoff_index: np.ndarray
    leg_failed: np.ndarray
    goals: np.ndarray
    deliveries: np.ndarray
    failures: np.ndarray
    first_goal_t: np.ndarray
    min_robot_distance: np.ndarray
    out_of_bounds: np.ndarray
    rngs: list[np.random.Generator] = field(default_factory=list)

    def select(self, index: np.ndarray) -> dict[str, np.ndarray]:
        """The counters of episodes ``index`` as a dict of arrays (for evaluation)."""
        return {name: getattr(self, name)[index] for name in (
            "labels", "goals", "deliveries", "failures", "first_goal_t", "min_robot_distance", "out_of_bounds")}


def initial_state(labels: np.ndarray, rngs: list[np.random.Generator], xy: np.ndarray,
                  config: dict[str, Any]) -> BehaviourState:
    """The behaviour state at reset: first targets and phases for people standing at ``xy``."""
    e = len(labels)
    target = np.zeros((e, 2))
    phase = np.zeros(e, dtype=np.int8)
    dropoff_index = np.zeros(e, dtype=np.int64)
    drops = dropoffs(config)
    approach = approach_point(config)
    for i, label in enumerate(labels):
        if label == COL:
            target[i], phase[i] = approach, P_APPROACH
        elif label == ADV:
            dropoff_index[i] = int(rngs[i].integers(len(drops)))
            target[i], phase[i] = drops[dropoff_index[i]], P_DELIVER
        else:
            target[i], phase[i] = sample_waypoint(rngs[i], config, xy[i]), P_EXPLORE
    robot = np.array([config["robot"]["x"], config["robot"]["y"]])
    return BehaviourState(
        labels=np.asarray(labels, dtype=np.int8), target=target, phase=phase, dropoff_index=dropoff_index,
        leg_failed=np.zeros(e, dtype=bool), goals=np.zeros(e, dtype=np.int64),
        deliveries=np.zeros(e, dtype=np.int64), failures=np.zeros(e, dtype=np.int64),
        first_goal_t=np.full(e, np.nan), min_robot_distance=np.linalg.norm(xy - robot, axis=1),
        out_of_bounds=np.zeros(e, dtype=bool), rngs=list(rngs),
    )


@dataclass
class StepOutcome:
    """What one control step did, per episode."""

    reward: np.ndarray
    goal: np.ndarray      # reached a goal this step (arrival, completed delivery, waypoint)
    failed: np.ndarray    # adversarial: came within the clearance this step (first time on this leg)
    left: np.ndarray      # left the lab this step


def update(state: BehaviourState, prev_xy: np.ndarray, xy: np.ndarray, v: np.ndarray, omega: np.ndarray,
           t: float, in_bounds: np.ndarray, config: dict[str, Any]) -> StepOutcome:
    """Score the step from ``prev_xy`` to ``xy`` and re-target episodes whose goal was reached.

    ``t`` is the time (s) of the new state. Mutates ``state`` in place.
    """
    dt = 1.0 / config["rates"]["control_hz"]
    labels = state.labels
    robot = np.array([config["robot"]["x"], config["robot"]["y"]])
    progress = np.linalg.norm(state.target - prev_xy, axis=1) - np.linalg.norm(state.target - xy, axis=1)
    reward = PROGRESS_GAIN * progress - TURN_COST * np.abs(omega) * dt
    reward -= np.where(labels == NEU, TURN_COST * np.abs(v) * dt, 0.0)

    d_robot = np.linalg.norm(xy - robot, axis=1)
    state.min_robot_distance = np.minimum(state.min_robot_distance, d_robot)
    clearance = config["behaviours"]["adversarial"]["clearance"]
    failed = (labels == ADV) & (d_robot < clearance) & ~state.leg_failed
    state.leg_failed |= failed
    state.failures += failed
    state.phase[failed] = P_FAILED
    reward += np.where(failed, FAIL_PENALTY, 0.0)
    adv = config["behaviours"]["adversarial"]
    if adv["margin_penalty"] > 0.0:  # shaping: discourage skimming the clearance disc
        inside = np.clip((clearance + adv["margin"] - d_robot) / max(adv["margin"], 1e-9), 0.0, 1.0)
        reward -= np.where(labels == ADV, adv["margin_penalty"] * inside, 0.0)

    left = ~in_bounds & ~state.out_of_bounds
    state.out_of_bounds |= ~in_bounds
    reward += np.where(left, FAIL_PENALTY, 0.0)

    reached = np.linalg.norm(state.target - xy, axis=1) <= arrival_radii(config)[labels]
    goal = np.zeros(len(labels), dtype=bool)

    col = labels == COL
    engaged_radius = config["behaviours"]["collaborative"]["engaged_radius"]
    arrive = col & reached & (state.phase == P_APPROACH)
    state.phase[arrive] = P_ENGAGED
    state.phase[col & (state.phase == P_ENGAGED) & (d_robot > engaged_radius)] = P_APPROACH
    goal |= arrive

    adv_reached = (labels == ADV) & reached
    delivered = adv_reached & ~state.leg_failed
    state.deliveries += delivered
    goal |= delivered
    if adv_reached.any():
        drops = dropoffs(config)
        state.dropoff_index[adv_reached] = (state.dropoff_index[adv_reached] + 1) % len(drops)
        state.target[adv_reached] = drops[state.dropoff_index[adv_reached]]
        state.leg_failed[adv_reached] = False
        state.phase[adv_reached] = P_DELIVER

    visited = (labels == NEU) & reached
    goal |= visited
    for i in np.flatnonzero(visited):
        state.target[i] = sample_waypoint(state.rngs[i], config, xy[i])

    state.goals += goal
    first = goal & np.isnan(state.first_goal_t)
    state.first_goal_t[first] = t
    reward += np.where(goal, GOAL_BONUS, 0.0)
    return StepOutcome(reward=reward, goal=goal, failed=failed, left=left)


def engaged_actions(yaw: np.ndarray, xy: np.ndarray, config: dict[str, Any]) -> np.ndarray:
    """(k, 2) hold actions for engaged collaborators: stop (a1 = -1) and turn to face the robot."""
    robot = np.array([config["robot"]["x"], config["robot"]["y"]])
    bearing = np.arctan2(robot[1] - xy[:, 1], robot[0] - xy[:, 0])
    error = np.arctan2(np.sin(bearing - yaw), np.cos(bearing - yaw))
    turn = np.clip(2.0 * error, -1.0, 1.0)
    return np.stack([-np.ones_like(turn), turn], axis=1)
