"""Goals of a world with one controller for every class (3.0): shared route, commitment, class goals.

With ``behaviours.controller: shared`` one goal-conditioned policy walks every person; the class
enters only through what the episode draws, and none of it before the commitment time:

* **before commitment** every person walks the shared route: via points drawn one after another in
  ``behaviours.route.via_region`` (passed within ``via_radius``), pausing at some of them
  (``behaviours.pause``), with the adversary's keep-out disc around the robot
  (``clearance + margin``). Phase ``route``. The draws (via points, pauses) come from the person's
  own generator in the same order whatever the class, and the controller sees the same
  observation, so two episodes with the same seed and different classes are identical, bit for bit,
  up to the commitment frame (``tests/generator/test_world_3_0.py``).
* **the commitment time** is drawn per episode from one lognormal for every class
  (``behaviours.commit``: median ``time_median_s``, log std ``time_sigma``, clipped to
  ``time_min_s..time_max_s``); at that frame (:attr:`BehaviourState.commit_frame`) the target
  becomes the class goal, mid-stride if need be.
* **after commitment**: a collaborator walks to its approach point (keep-out
  ``behaviours.collaborative.keep_out``, 0: none; it brakes and holds engaged as in 2.0), an
  adversary delivers to its drop-off tables in turn (keep-out ``clearance + margin``, failing a
  delivery within ``clearance``), a neutral walks random waypoints (keep-out
  ``behaviours.neutral.keep_out``). Their goal draws come from the episode's world generator.

One reward for every leg (the controller cannot know the class): ``5 * progress - 2 * |omega| * dt``,
+100 at a via point or goal, ``margin_penalty * clip((R - d) / margin, 0, 1)`` inside a keep-out disc
of radius ``R`` (``d`` the distance to the robot centre), -100 once per leg for coming within
``R - margin`` (for the adversary: the clearance), -100 for leaving the lab.

The person's glance rate at the robot (:attr:`BehaviourState.glance_rate`) is drawn here too, as a
Gamma variate with shape ``behaviours.gaze.shape`` and mean ``behaviours.<class>.glance_rate_mean``;
the draw is scaled after it is made, so it uses the generator the same way for every class.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from generator import behaviours as bh
from generator.episodes import INTENTS
from generator.layout import Layout

TRAIN_LEGS = {"route": 0.3, "approach": 0.2, "deliver": 0.3, "explore": 0.2}
"""Share of training episodes that walk each kind of leg (see :func:`train_start`)."""


def shared(config: dict[str, Any]) -> bool:
    """True when ``config`` drives every class with one controller."""
    return config["behaviours"]["controller"] == "shared"


def route_keep_out(config: dict[str, Any]) -> float:
    """The keep-out radius every person has before commitment: the adversary's (clearance + margin)."""
    adv = config["behaviours"]["adversarial"]
    return float(adv["clearance"] + adv["margin"])


def class_keep_out(config: dict[str, Any]) -> np.ndarray:
    """(3,) keep-out radius after commitment, per label."""
    beh = config["behaviours"]
    out = {"adversarial": route_keep_out(config), "collaborative": beh["collaborative"]["keep_out"],
           "neutral": beh["neutral"]["keep_out"]}
    return np.array([out[name] for name in INTENTS], dtype=np.float64)


def draw_commit_step(rng: np.random.Generator, config: dict[str, Any]) -> int:
    """The control step at which a person commits (one lognormal for every class, clipped)."""
    commit = config["behaviours"]["commit"]
    seconds = commit["time_median_s"] * np.exp(commit["time_sigma"] * rng.standard_normal())
    seconds = float(np.clip(seconds, commit["time_min_s"], commit["time_max_s"]))
    return round(seconds * config["rates"]["control_hz"])


def draw_glance_rate(rng: np.random.Generator, label: int, config: dict[str, Any]) -> float:
    """Glances at the robot per second: Gamma(shape, mean / shape) with the class's mean (0 when the mean is 0)."""
    shape = float(config["behaviours"]["gaze"]["shape"])
    unit = rng.gamma(shape, 1.0)  # drawn for every class, so the generator's later draws do not depend on it
    mean = float(config["behaviours"][INTENTS[int(label)]]["glance_rate_mean"])
    return unit * mean / shape


def initial_state(labels: np.ndarray, rngs: list[np.random.Generator], people: list[np.random.Generator],
                  traits: list[np.random.Generator], xy: np.ndarray, config: dict[str, Any],
                  layout: Layout) -> bh.BehaviourState:
    """The behaviour state at reset: everybody on the shared route toward a first via point.

    ``rngs`` draw the class goals after commitment, ``people`` the via points and pauses, ``traits``
    (after the layout) the commitment step and the glance rate.
    """
    e = len(labels)
    target = np.array([bh.sample_via(rng, config) for rng in people]).reshape(e, 2)
    commit_step = np.array([draw_commit_step(rng, config) for rng in traits], dtype=np.int64)
    glance = np.array([draw_glance_rate(rng, lab, config) for rng, lab in zip(traits, labels, strict=True)])
    return bh.BehaviourState(
        labels=np.asarray(labels, dtype=np.int8), target=target, phase=np.full(e, bh.P_ROUTE, dtype=np.int8),
        dropoff_index=np.zeros(e, dtype=np.int64), leg_failed=np.zeros(e, dtype=bool),
        goals=np.zeros(e, dtype=np.int64), deliveries=np.zeros(e, dtype=np.int64),
        failures=np.zeros(e, dtype=np.int64), first_goal_t=np.full(e, np.nan),
        min_robot_distance=np.linalg.norm(xy - layout.robot_xy, axis=1), out_of_bounds=np.zeros(e, dtype=bool),
        rngs=list(rngs), person_rngs=list(people), layout=layout,
        keep_out=np.full(e, route_keep_out(config)), committed=np.zeros(e, dtype=bool), commit_step=commit_step,
        commit_frame=np.full(e, -1, dtype=np.int32), glance_rate=glance,
    )


def commit(state: bh.BehaviourState, index: np.ndarray, xy: np.ndarray, step: int, config: dict[str, Any]) -> None:
    """Episodes ``index`` leave the shared route now: their target becomes the class goal."""
    layout = state.layout
    assert layout is not None
    keep_out = class_keep_out(config)
    for i in np.asarray(index, dtype=np.int64):
        label = int(state.labels[i])
        if label == bh.COL:
            state.target[i], state.phase[i] = layout.approach[i], bh.P_APPROACH
        elif label == bh.ADV:
            state.dropoff_index[i] = int(state.rngs[i].integers(layout.dropoffs.shape[1]))
            state.target[i], state.phase[i] = layout.dropoffs[i, state.dropoff_index[i]], bh.P_DELIVER
        else:
            state.target[i] = bh.sample_waypoint(state.rngs[i], config, xy[i], layout.robot_pose[i])
            state.phase[i] = bh.P_EXPLORE
        state.keep_out[i] = keep_out[label]
        state.leg_failed[i] = False
        state.committed[i] = True
        state.commit_frame[i] = step


def update(state: bh.BehaviourState, prev_xy: np.ndarray, xy: np.ndarray, v: np.ndarray, omega: np.ndarray,
           step: int, in_bounds: np.ndarray, config: dict[str, Any], commit_now: bool = True) -> bh.StepOutcome:
    """Score the step from ``prev_xy`` to ``xy`` (the new state is control step ``step``), re-target
    episodes that reached their via point or goal, and commit those whose time has come
    (``commit_now``; training legs never commit). Mutates ``state`` in place."""
    layout = state.layout
    assert layout is not None
    rate = config["rates"]["control_hz"]
    labels = state.labels
    progress = np.linalg.norm(state.target - prev_xy, axis=1) - np.linalg.norm(state.target - xy, axis=1)
    reward = bh.PROGRESS_GAIN * progress - bh.TURN_COST * np.abs(omega) / rate

    d_robot = np.linalg.norm(xy - layout.robot_xy, axis=1)
    state.min_robot_distance = np.minimum(state.min_robot_distance, d_robot)
    adv = config["behaviours"]["adversarial"]
    margin = max(adv["margin"], 1e-9)
    disc = state.keep_out > 0
    reward -= np.where(disc, adv["margin_penalty"] * np.clip((state.keep_out - d_robot) / margin, 0.0, 1.0), 0.0)
    breach = disc & (d_robot < state.keep_out - adv["margin"]) & ~state.leg_failed
    state.leg_failed |= breach
    reward += np.where(breach, bh.FAIL_PENALTY, 0.0)
    failed_delivery = breach & state.committed & (labels == bh.ADV)
    state.failures += failed_delivery
    state.phase[failed_delivery] = bh.P_FAILED

    left = ~in_bounds & ~state.out_of_bounds
    state.out_of_bounds |= ~in_bounds
    reward += np.where(left, bh.FAIL_PENALTY, 0.0)

    to_target = np.linalg.norm(state.target - xy, axis=1)
    route = ~state.committed
    via = route & (to_target <= config["behaviours"]["route"]["via_radius"])
    for i in np.flatnonzero(via):
        state.target[i] = bh.sample_via(state.person_rngs[i], config)
        state.leg_failed[i] = False
    reached = state.committed & (to_target <= bh.arrival_radii(config)[labels])

    col = labels == bh.COL
    arrive = col & reached & (state.phase == bh.P_APPROACH)
    state.phase[arrive] = bh.P_ENGAGED
    state.phase[col & state.committed & (state.phase == bh.P_ENGAGED)
                & (d_robot > config["behaviours"]["collaborative"]["engaged_radius"])] = bh.P_APPROACH

    adv_reached = (labels == bh.ADV) & reached
    delivered = adv_reached & ~state.leg_failed
    state.deliveries += delivered
    for i in np.flatnonzero(adv_reached):
        state.dropoff_index[i] = (state.dropoff_index[i] + 1) % layout.dropoffs.shape[1]
        state.target[i] = layout.dropoffs[i, state.dropoff_index[i]]
        state.leg_failed[i] = False
        state.phase[i] = bh.P_DELIVER

    visited = (labels == bh.NEU) & reached
    for i in np.flatnonzero(visited):
        state.target[i] = bh.sample_waypoint(state.rngs[i], config, xy[i], layout.robot_pose[i])
        state.leg_failed[i] = False

    goal = arrive | delivered | visited
    state.goals += goal
    first = goal & np.isnan(state.first_goal_t)
    state.first_goal_t[first] = step / rate
    reward += np.where(goal | via, bh.GOAL_BONUS, 0.0)
    if commit_now:
        due = np.flatnonzero(route & (step >= state.commit_step))
        if due.size:
            commit(state, due, xy, step, config)
    return bh.StepOutcome(reward=reward, goal=goal, failed=breach, left=left, via=via,
                          arrived=via | adv_reached | visited)


def train_start(i: int, rng: np.random.Generator, xy: np.ndarray, state: bh.BehaviourState,
                config: dict[str, Any], v_top: float) -> tuple[float, float | None]:
    """A training episode of the shared controller: one leg of any class, or of the shared route.

    The leg is drawn with the shares of :data:`TRAIN_LEGS`: a route leg (toward a via point, the
    route's keep-out), an approach leg (a collaborator's), a delivery leg (an adversary's, half of them
    from a table toward the other, as after a delivery) or an exploration leg (a neutral's). Starts:
    the spawn region at rest (as at the start of an episode), the via region walking at a random speed
    in a random direction (as at commitment, mid-stride), or anywhere outside 1.5 m of the robot.
    The episode's label is set to the class whose leg it walks (record mode never calls this).
    Returns the initial speed and heading (None: keep the drawn one).
    """
    layout = state.layout
    assert layout is not None
    legs = list(TRAIN_LEGS)
    leg = legs[int(rng.choice(len(legs), p=list(TRAIN_LEGS.values())))]
    robot = layout.robot_xy[i]

    def anywhere(min_robot: float) -> np.ndarray:
        for _ in range(64):
            point = bh.sample_waypoint(rng, config, np.array([-10.0, -10.0]), layout.robot_pose[i])
            if np.linalg.norm(point - robot) >= min_robot:
                return point
        return xy[i]

    walking = (float(rng.uniform(0.0, v_top)), float(rng.uniform(-np.pi, np.pi)))
    start = rng.random()
    if leg == "route":
        if start < 0.5:
            xy[i] = anywhere(1.5)
            return walking
        return 0.0, None
    label = {"approach": bh.COL, "deliver": bh.ADV, "explore": bh.NEU}[leg]
    state.labels[i] = label
    state.committed[i] = True
    state.commit_frame[i] = 0
    state.keep_out[i] = class_keep_out(config)[label]
    if leg == "deliver" and start < 0.4:
        k = layout.dropoffs.shape[1]
        begin = int(rng.integers(k))
        xy[i] = layout.dropoffs[i, begin] + rng.uniform(-0.2, 0.2, size=2)
        state.dropoff_index[i] = (begin + 1) % k
        state.target[i], state.phase[i] = layout.dropoffs[i, state.dropoff_index[i]], bh.P_DELIVER
        return walking
    if start < 0.75:
        xy[i] = bh.sample_via(rng, config) if start < 0.5 else anywhere(1.5)
        speed, heading = walking
    else:
        speed, heading = 0.0, None
    if leg == "approach":
        state.target[i], state.phase[i] = layout.approach[i], bh.P_APPROACH
    elif leg == "deliver":
        state.dropoff_index[i] = int(rng.integers(layout.dropoffs.shape[1]))
        state.target[i], state.phase[i] = layout.dropoffs[i, state.dropoff_index[i]], bh.P_DELIVER
    else:
        state.target[i] = bh.sample_waypoint(rng, config, xy[i], layout.robot_pose[i])
        state.phase[i] = bh.P_EXPLORE
    return speed, heading
