"""Behaviour rules of the three intents: targets, rewards, phases and goal re-targeting.

Everything here is vectorized over the ``E`` episodes of a batch (see :mod:`generator.batch`),
and each episode draws its random choices (first drop-off, neutral waypoints) from its own
generator, so an episode never depends on which others share its batch.

Rules (docs/design.md section 3; the numbers live in ``sim_params.yaml``):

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
  the person and clear of the robot, drawn inside ``waypoint_margin`` of the walls (optionally
  only in front of the robot, and a ``near_robot_share`` of them in a ring near it).
* **shared route** (``behaviours.route``, off in 1.0): every class first walks through
  ``via_min..via_max`` via points drawn in the same region, then heads for its own goal, so the
  start of a route says nothing about the intent. A via point is passed within ``via_radius``;
  for neutrals it counts as a visited waypoint. The frame from which the class goal is the target
  is the episode's ``commit_frame`` (0 without a route).

These are the rules of the worlds with one policy per intent (1.0, 2.0). A world with one shared
controller (3.0) plans its goals with :mod:`generator.planner`, on the same :class:`BehaviourState`.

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
from generator.layout import Layout, approach_point, dropoffs  # the config's one layout (1.0, 2.0)

ADV, COL, NEU = (INTENTS.index(name) for name in ("adversarial", "collaborative", "neutral"))
P_APPROACH, P_ENGAGED, P_DELIVER, P_EXPLORE, P_FAILED, P_ROUTE = (PHASES.index(name) for name in PHASES)

PROGRESS_GAIN = 5.0
TURN_COST = 2.0
GOAL_BONUS = 100.0
FAIL_PENALTY = -100.0
_MIN_LEG = 1.5  # m: a new neutral waypoint is at least this far from the person
_WAYPOINT_TRIES = 64


def arrival_radii(config: dict[str, Any]) -> np.ndarray:
    """(3,) arrival radius per label (index by ``labels``)."""
    beh = config["behaviours"]
    return np.array([beh[name]["arrival_radius"] for name in INTENTS], dtype=np.float64)


def sample_waypoint(rng: np.random.Generator, config: dict[str, Any], here: np.ndarray,
                    robot_pose: np.ndarray | None = None) -> np.ndarray:
    """A neutral waypoint: inside the wall margin, clear of the robot, at least ``_MIN_LEG`` from ``here``.

    With ``waypoints_behind_robot`` false it also lies at least ``behind_margin`` in front of the
    robot; a ``near_robot_share`` of the waypoints are drawn in the ring ``near_robot_min..max``
    around the robot (its front half), so neutral people also pass close by. ``robot_pose`` (3,) is
    the episode's robot (default: the config's).
    """
    world, robot = config["world"], config["robot"]
    neutral = config["behaviours"]["neutral"]
    margin = neutral["waypoint_margin"]
    keep_out = robot["radius"] + config["human"]["radius"] + 0.5
    x, y, yaw = (robot["x"], robot["y"], robot["yaw"]) if robot_pose is None else (float(v) for v in robot_pose)
    centre = np.array([x, y])
    heading = np.array([np.cos(yaw), np.sin(yaw)])
    near = neutral["near_robot_share"] > 0.0 and rng.random() < neutral["near_robot_share"]
    point = here
    for _ in range(_WAYPOINT_TRIES):
        if near:
            radius = rng.uniform(neutral["near_robot_min"], neutral["near_robot_max"])
            angle = yaw + rng.uniform(-np.pi / 2, np.pi / 2)
            point = centre + radius * np.array([np.cos(angle), np.sin(angle)])
        else:
            point = np.array([rng.uniform(margin, world["lab_width"] - margin),
                              rng.uniform(margin, world["lab_length"] - margin)])
        inside = (margin <= point[0] <= world["lab_width"] - margin
                  and margin <= point[1] <= world["lab_length"] - margin)
        in_front = neutral["waypoints_behind_robot"] or float((point - centre) @ heading) >= neutral["behind_margin"]
        if (np.linalg.norm(point - centre) > keep_out and np.linalg.norm(point - here) >= _MIN_LEG
                and inside and in_front):
            return point
    return point


def sample_via(rng: np.random.Generator, config: dict[str, Any]) -> np.ndarray:
    """A shared via point, uniform in ``behaviours.route.via_region``."""
    x0, x1, y0, y1 = config["behaviours"]["route"]["via_region"]
    return np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])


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
    # shared route (behaviours.route): via points left, the class goal waiting behind them, and the
    # per-person generators the via points and pauses are drawn from (not the world's, so 1.0 is untouched)
    via_left: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    goal_target: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    person_rngs: list[np.random.Generator] = field(default_factory=list)
    # the episode's commitment: the frame from which its class goal is the target (-1: not yet)
    commit_frame: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))
    # the shared-controller world (generator.planner): per-episode layout, keep-out radius, commitment, gaze
    layout: Layout | None = None
    keep_out: np.ndarray = field(default_factory=lambda: np.zeros(0))
    committed: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    commit_step: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    glance_rate: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def select(self, index: np.ndarray) -> dict[str, np.ndarray]:
        """The counters of episodes ``index`` as a dict of arrays (for evaluation)."""
        return {name: getattr(self, name)[index] for name in (
            "labels", "goals", "deliveries", "failures", "first_goal_t", "min_robot_distance", "out_of_bounds")}


def initial_state(labels: np.ndarray, rngs: list[np.random.Generator], xy: np.ndarray,
                  config: dict[str, Any], person_rngs: list[np.random.Generator] | None = None) -> BehaviourState:
    """The behaviour state at reset: first targets and phases for people standing at ``xy``.

    ``person_rngs`` (one per episode) draw the shared via points; without them there are none.
    """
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
    goal_target = target.copy()
    via_left = np.zeros(e, dtype=np.int64)
    route = config["behaviours"]["route"]
    if person_rngs is not None and route["via_max"] > 0:
        for i, rng in enumerate(person_rngs):
            via_left[i] = int(rng.integers(route["via_min"], route["via_max"] + 1))
            if via_left[i]:
                target[i] = sample_via(rng, config)
    return BehaviourState(
        labels=np.asarray(labels, dtype=np.int8), target=target, phase=phase, dropoff_index=dropoff_index,
        leg_failed=np.zeros(e, dtype=bool), goals=np.zeros(e, dtype=np.int64),
        deliveries=np.zeros(e, dtype=np.int64), failures=np.zeros(e, dtype=np.int64),
        first_goal_t=np.full(e, np.nan), min_robot_distance=np.linalg.norm(xy - robot, axis=1),
        out_of_bounds=np.zeros(e, dtype=bool), rngs=list(rngs), via_left=via_left, goal_target=goal_target,
        person_rngs=list(person_rngs or []), commit_frame=np.where(via_left > 0, -1, 0).astype(np.int32),
    )


@dataclass
class StepOutcome:
    """What one control step did, per episode."""

    reward: np.ndarray
    goal: np.ndarray      # reached a goal this step (arrival, completed delivery, waypoint)
    failed: np.ndarray    # adversarial: came within the clearance this step (first time on this leg)
    left: np.ndarray      # left the lab this step
    via: np.ndarray | None = None      # passed a shared via point this step
    arrived: np.ndarray | None = None  # reached a via point, a drop-off or a waypoint (where people may pause)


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

    on_via = state.via_left > 0 if len(state.via_left) else np.zeros(len(labels), dtype=bool)
    reached = (np.linalg.norm(state.target - xy, axis=1) <= arrival_radii(config)[labels]) & ~on_via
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

    via = on_via & (np.linalg.norm(state.target - xy, axis=1) <= config["behaviours"]["route"]["via_radius"])
    for i in np.flatnonzero(via):
        state.via_left[i] -= 1
        if state.via_left[i] > 0:
            state.target[i] = sample_via(state.person_rngs[i], config)
        elif labels[i] == NEU:  # the goal drawn at reset may now be too close: draw the next waypoint from here
            state.target[i] = sample_waypoint(state.rngs[i], config, xy[i])
        else:
            state.target[i] = state.goal_target[i]
        if state.via_left[i] == 0:
            state.commit_frame[i] = round(t * config["rates"]["control_hz"])
    goal |= via & (labels == NEU)  # a via point is a waypoint to a neutral walker

    state.goals += goal
    first = goal & np.isnan(state.first_goal_t)
    state.first_goal_t[first] = t
    reward += np.where(goal | via, GOAL_BONUS, 0.0)
    return StepOutcome(reward=reward, goal=goal, failed=failed, left=left, via=via,
                       arrived=via | adv_reached | visited)


def engaged_actions(yaw: np.ndarray, xy: np.ndarray, config: dict[str, Any],
                    robot_xy: np.ndarray | None = None) -> np.ndarray:
    """(k, 2) hold actions for engaged collaborators: stop (a1 = -1) and turn to face the robot
    (``robot_xy`` (k, 2) each one's robot; default the config's)."""
    robot = np.array([config["robot"]["x"], config["robot"]["y"]]) if robot_xy is None else robot_xy.T
    bearing = np.arctan2(robot[1] - xy[:, 1], robot[0] - xy[:, 0])
    error = np.arctan2(np.sin(bearing - yaw), np.cos(bearing - yaw))
    turn = np.clip(2.0 * error, -1.0, 1.0)
    return np.stack([-np.ones_like(turn), turn], axis=1)
