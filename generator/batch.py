"""Lockstep stepping of many episodes: one pymunk space, vectorized behaviour, one policy call.

:class:`LabBatch` is the one implementation of the lab's dynamics; the gymnasium environment
(:mod:`generator.env`) is a batch of one and the recorder (:mod:`generator.recorder`) a batch of
many, so the two cannot disagree.

Observation (12-D, float32), egocentric and the same layout for every intent (only the target
differs); ``S = 0.2`` scales metres, bearings are measured from the heading, counter-clockwise:

====  =====================================================================
0     distance to the current target times ``S``
1-2   sin, cos of the target's bearing
3     distance to the robot centre times ``S``
4-5   sin, cos of the robot's bearing
6     forward speed ``v / v_max``
7     yaw rate ``omega / omega_max``
8-11  distance to the walls straight ahead, to the left, to the right and behind, times ``S``
====  =====================================================================

Actions ``(a1, a2)`` in [-1, 1] command ``v = (a1 + 1) / 2 * v_top`` and
``omega = a2 * omega_max``; the person's actual speed and yaw rate move toward the command by at
most ``accel_max * dt`` and ``alpha_max * dt`` per step. ``v_top`` is the person's preferred
walking speed, drawn per episode in ``human.preferred_speed_min..max`` and capped at ``v_max``
(1.0: always ``v_max``);
observation 6 is ``v / v_top``, so one policy serves slow and fast walkers.

Braking (``behaviours.collaborative.brake``, off in 1.0): an approaching collaborator's commanded
speed is capped at about ``sqrt(2 accel_max d)`` (``d`` to the approach point), so with the bounded
deceleration it stops there instead of walking into the robot.

Pauses (``behaviours.pause``, off in 1.0): in record mode a person who reaches a via point, a
drop-off or a waypoint stops there with that probability for a uniform ``min_s..max_s``
(the hold replaces the policy's action, like the engaged collaborator's).

One shared controller (``behaviours.controller: shared``, the 3.0 world): the goals come from
:mod:`generator.planner` (shared route, commitment, class goals), the layout is drawn per episode
(:mod:`generator.layout`), and the observation has a 13th entry, the radius of the keep-out disc
around the robot times ``S`` (entries 3-5 are that disc's centre): the policy never sees the class.

====  =====================================================================
12    keep-out radius around the robot times ``S`` (shared controller only)
====  =====================================================================

Modes: ``"record"`` (data generation) runs ``episode.duration_s`` and continues after every goal
(collaborators hold engaged, adversaries alternate drop-offs, neutrals re-target); nothing
terminates except leaving the lab. ``"train"`` (agent training) ends an episode at its first goal,
failed delivery or exit, truncates at ``duration_s``, and draws varied start states so that one
go-to-target policy covers every leg it will walk in data generation (see :func:`_train_start`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from generator import behaviours as bh
from generator import planner
from generator.errors import GeneratorError
from generator.layout import draw_layout, fixed_layout, jitters, layout_rngs
from generator.world import LabWorld
from schemas.kit.params import OneOf, Param

OBS_DIM = 12
SHARED_OBS_DIM = 13  # the shared controller also sees the keep-out radius
OBS_SCALE = 0.2
OBS_BOUND = 5.0
MODES = ("record", "train")
MODE = Param("mode", OneOf(MODES), caller="LabBatch",
             fix="Use 'record' for data generation or 'train' for agent training.")


@dataclass
class StepResult:
    """One lockstep step of ``E`` episodes."""

    obs: np.ndarray          # (E, 12) float32
    reward: np.ndarray       # (E,) float64
    terminated: np.ndarray   # (E,) bool
    truncated: np.ndarray    # (E,) bool
    actions: np.ndarray      # (E, 2) float32, the actions applied (engaged hold included)
    outcome: bh.StepOutcome


def episode_rngs(seeds: np.ndarray) -> tuple[list[np.random.Generator], list[np.random.Generator]]:
    """Per-episode (world, action-noise) generators derived from each episode's seed only."""
    world, noise = [], []
    for seed in np.asarray(seeds, dtype=np.int64):
        a, b = np.random.SeedSequence(int(seed)).spawn(2)
        world.append(np.random.default_rng(a))
        noise.append(np.random.default_rng(b))
    return world, noise


def person_rngs(seeds: np.ndarray) -> list[np.random.Generator]:
    """Per-episode generators of the person's own traits (preferred speed, via points, pauses).

    The third child of the episode's seed sequence: the first two (:func:`episode_rngs`) are drawn
    exactly as before these traits existed, so worlds without them are unchanged.
    """
    return [np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(3)[2])
            for seed in np.asarray(seeds, dtype=np.int64)]


class LabBatch:
    """``n`` episodes of the lab stepped in lockstep.

    Args:
        config: validated config (:func:`generator.config.load_config`).
        n: number of episodes.
        mode: ``"record"`` or ``"train"`` (see the module docstring).
        duration_s: episode length; defaults to the config's ``episode.duration_s``.
    """

    def __init__(self, config: dict[str, Any], n: int, mode: str = "record", duration_s: float | None = None) -> None:
        MODE.check(mode, GeneratorError)
        self.config = config
        self.n = int(n)
        self.mode = mode
        self.world = LabWorld(config, self.n)
        self.shared = planner.shared(config)
        self.obs_dim = SHARED_OBS_DIM if self.shared else OBS_DIM
        human = config["human"]
        self.v_max, self.omega_max = float(human["v_max"]), float(human["omega_max"])
        self.dv = float(human["accel_max"]) * self.world.dt
        self.domega = float(human["alpha_max"]) * self.world.dt
        self.rate_hz = int(config["rates"]["control_hz"])
        self.max_steps = round((duration_s or config["episode"]["duration_s"]) * self.rate_hz)
        self.v = np.zeros(self.n)
        self.v_top = np.full(self.n, self.v_max)
        self.pause_left = np.zeros(self.n, dtype=np.int64)
        self.omega = np.zeros(self.n)
        self.xy = np.zeros((self.n, 2))
        self.steps = 0
        self.state: bh.BehaviourState | None = None

    @property
    def yaw(self) -> np.ndarray:
        """(n,) current headings (rad)."""
        return self.world.yaw

    def reset(self, labels: np.ndarray, seeds: np.ndarray) -> np.ndarray:
        """Start every episode: label ``labels[i]`` seeded with ``seeds[i]``; return the (n, 12) observation."""
        labels = np.asarray(labels, dtype=np.int8)
        if labels.shape != (self.n,) or np.asarray(seeds).shape != (self.n,):
            raise GeneratorError(f"reset needs {self.n} labels and {self.n} seeds, got shapes "
                                 f"{labels.shape} and {np.asarray(seeds).shape}.")
        rngs, _ = episode_rngs(seeds)
        people = person_rngs(seeds)
        spawn, human = self.config["spawn"], self.config["human"]
        xy = np.zeros((self.n, 2))
        yaw = np.zeros(self.n)
        for i, rng in enumerate(rngs):
            xy[i] = rng.uniform(spawn["x_min"], spawn["x_max"]), rng.uniform(spawn["y_min"], spawn["y_max"])
            yaw[i] = rng.uniform(-np.pi, np.pi)
        if human["preferred_speed_min"] < human["preferred_speed_max"]:
            drawn = np.array([r.uniform(human["preferred_speed_min"], human["preferred_speed_max"]) for r in people])
        else:
            drawn = np.full(self.n, float(human["preferred_speed_max"]))
        self.v_top = np.minimum(drawn, self.v_max)  # v_max bounds everyone
        speed = np.zeros(self.n)
        if self.shared:
            state = self._shared_state(labels, seeds, rngs, people, xy, yaw, speed)
        else:
            state = bh.initial_state(labels, rngs, xy, self.config, people)
            if self.mode == "train":
                for i, rng in enumerate(rngs):
                    speed[i] = _train_start(i, rng, xy, state, self.config, people[i], float(self.v_top[i]))
        self.world.place(np.arange(self.n), xy, yaw)
        self.xy = self.world.positions()
        self.v[:] = speed
        self.omega[:] = 0.0
        self.pause_left[:] = 0
        self.steps = 0
        state.min_robot_distance = np.linalg.norm(self.xy - self.world.robot_xy, axis=1)
        self.state = state
        return self.observe()

    def _shared_state(self, labels: np.ndarray, seeds: np.ndarray, rngs: list[np.random.Generator],
                      people: list[np.random.Generator], xy: np.ndarray, yaw: np.ndarray,
                      speed: np.ndarray) -> bh.BehaviourState:
        """The planner's state at reset (shared controller): the drawn layout, the route, the training legs."""
        traits = layout_rngs(seeds)
        layout = draw_layout(self.config, traits) if jitters(self.config) else fixed_layout(self.config, self.n)
        if jitters(self.config):
            self.world.place_robots(layout.robot_xy)
        state = planner.initial_state(labels, rngs, people, traits, xy, self.config, layout)
        if self.mode == "train":
            for i, rng in enumerate(rngs):
                speed[i], heading = planner.train_start(i, rng, xy, state, self.config, float(self.v_top[i]))
                if heading is not None:
                    yaw[i] = heading
        return state

    @property
    def robot_xy(self) -> np.ndarray:
        """(n, 2) each episode's robot position."""
        assert self.state is not None, "reset() first"
        if self.state.layout is not None:
            return self.state.layout.robot_xy
        return np.broadcast_to(self.world.robot_xy, (self.n, 2))

    def place(self, index: np.ndarray, xy: np.ndarray, yaw: np.ndarray) -> None:
        """Move episodes ``index`` to ``xy`` with heading ``yaw``, at rest (tests, demonstrations)."""
        index = np.atleast_1d(np.asarray(index, dtype=np.intp))
        self.world.place(index, np.asarray(xy, dtype=np.float64).reshape(-1, 2), np.atleast_1d(yaw))
        self.xy = self.world.positions()
        self.v[index] = 0.0
        self.omega[index] = 0.0

    def observe(self) -> np.ndarray:
        """(n, 12) float32 observation of the current state (layout in the module docstring); (n, 13) with a
        shared controller."""
        assert self.state is not None, "reset() first"
        xy, yaw = self.xy, self.world.yaw
        target = _polar(self.state.target - xy, yaw)
        robot = _polar((self.robot_xy if self.shared else self.world.robot_xy) - xy, yaw)
        walls = [_wall_distance(xy, yaw + turn, self.world.width, self.world.length)
                 for turn in (0.0, np.pi / 2, -np.pi / 2, np.pi)]
        extra = [self.state.keep_out * OBS_SCALE] if self.shared else []
        obs = np.stack([
            target[0] * OBS_SCALE, target[1], target[2], robot[0] * OBS_SCALE, robot[1], robot[2],
            self.v / self.v_top, self.omega / self.omega_max, *(w * OBS_SCALE for w in walls), *extra,
        ], axis=1)
        return np.clip(obs, -OBS_BOUND, OBS_BOUND).astype(np.float32)

    def step(self, actions: np.ndarray) -> StepResult:
        """Apply ``actions`` (n, 2) in [-1, 1] for one control step."""
        assert self.state is not None, "reset() first"
        actions = np.clip(np.asarray(actions, dtype=np.float64).reshape(self.n, 2), -1.0, 1.0)
        if self.mode == "record":
            hold = self.state.phase == bh.P_ENGAGED
            if hold.any():
                robots = self.robot_xy[hold] if self.shared else None
                actions[hold] = bh.engaged_actions(self.world.yaw[hold], self.xy[hold], self.config, robots)
            paused = self.pause_left > 0
            if paused.any():  # standing still: stop, no turning
                actions[paused] = (-1.0, 0.0)
                self.pause_left[paused] -= 1
        v_cmd = (actions[:, 0] + 1.0) * 0.5 * self.v_top
        if self.config["behaviours"]["collaborative"]["brake"]:
            v_cmd = np.minimum(v_cmd, self._braking_speed())
        omega_cmd = actions[:, 1] * self.omega_max
        self.v = self.v + np.clip(v_cmd - self.v, -self.dv, self.dv)
        self.omega = self.omega + np.clip(omega_cmd - self.omega, -self.domega, self.domega)
        prev = self.xy
        self.xy = self.world.step(self.v, self.omega)
        self.steps += 1
        if self.shared:
            outcome = planner.update(self.state, prev, self.xy, self.v, self.omega, self.steps,
                                     self.world.in_bounds(self.xy), self.config, commit_now=self.mode == "record")
        else:
            outcome = bh.update(self.state, prev, self.xy, self.v, self.omega, self.steps / self.rate_hz,
                                self.world.in_bounds(self.xy), self.config)
        if self.mode == "train":
            terminated = outcome.goal | outcome.failed | outcome.left
            if outcome.via is not None:
                terminated |= outcome.via  # a via leg is a leg of its own in training
        else:
            terminated = self.state.out_of_bounds.copy()
            self._start_pauses(outcome)
        truncated = np.full(self.n, self.steps >= self.max_steps) & ~terminated
        return StepResult(obs=self.observe(), reward=outcome.reward, terminated=terminated, truncated=truncated,
                          actions=actions.astype(np.float32), outcome=outcome)


    def _braking_speed(self) -> np.ndarray:
        """(n,) the fastest speed from which an approaching collaborator can still stop at its approach point:
        ``v`` with ``v^2 / 2a + v dt / 2 = d - 0.1`` (the stopping distance of the bounded deceleration in
        steps of ``dt``); no limit for everyone else."""
        assert self.state is not None
        state = self.state
        approaching = (state.labels == bh.COL) & (state.phase == bh.P_APPROACH)
        if len(state.via_left):
            approaching &= state.via_left == 0
        d = np.linalg.norm(state.target - self.xy, axis=1)
        accel = float(self.config["human"]["accel_max"])
        half = accel * self.world.dt / 2.0
        stop = -half + np.sqrt(half**2 + 2.0 * accel * np.maximum(d - 0.1, 0.0))
        return np.where(approaching, stop, np.inf)

    def _start_pauses(self, outcome: bh.StepOutcome) -> None:
        """Draw a pause for every person who just reached a via point, a drop-off or a waypoint."""
        pause = self.config["behaviours"]["pause"]
        if pause["probability"] <= 0.0 or outcome.arrived is None:
            return
        assert self.state is not None
        for i in np.flatnonzero(outcome.arrived):
            rng = self.state.person_rngs[i]
            if rng.random() < pause["probability"]:
                self.pause_left[i] = round(rng.uniform(pause["min_s"], pause["max_s"]) * self.rate_hz)


def _polar(delta: np.ndarray, yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance and (sin, cos) of the bearing of lab-frame offsets ``delta`` (n, 2) seen from heading ``yaw``."""
    distance = np.hypot(delta[:, 0], delta[:, 1])
    bearing = np.arctan2(delta[:, 1], delta[:, 0]) - yaw
    return distance, np.sin(bearing), np.cos(bearing)


def _wall_distance(xy: np.ndarray, direction: np.ndarray, width: float, length: float) -> np.ndarray:
    """(n,) distance from ``xy`` along ``direction`` (rad, lab frame) to the lab boundary, at most 2 * OBS_BOUND / S."""
    limit = OBS_BOUND / OBS_SCALE
    out = np.full(len(xy), limit)
    for axis, size in ((0, width), (1, length)):
        u = np.cos(direction) if axis == 0 else np.sin(direction)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(u > 1e-9, (size - xy[:, axis]) / u, np.where(u < -1e-9, -xy[:, axis] / u, limit))
        out = np.minimum(out, np.maximum(t, 0.0))
    return out


def _train_start(i: int, rng: np.random.Generator, xy: np.ndarray, state: bh.BehaviourState,
                 config: dict[str, Any], person: np.random.Generator | None = None, v_top: float | None = None
                 ) -> float:
    """Training start states: every leg the policy walks in data generation, and recoveries.

    Adversarial: 30 % start at a drop-off (0.2 m jitter) heading for the other one (the
    alternation legs), already walking at a random speed in [0, v_max] in a random direction
    (as after a delivery), 20 % anywhere in the room outside 1.5 m of the robot. Neutral: 50 %
    anywhere (later waypoints start there). Collaborative: 30 % anywhere outside 1.5 m of the
    robot (recovering from an overshoot). The rest start in the spawn region, at rest.
    With a shared route (``behaviours.route``) a third of the episodes walk one via leg (from the
    spawn region, as in data generation, or from anywhere in the room toward a via point); the others
    drop the via points and train the class's own legs as above.
    Returns the initial forward speed.
    """
    label = state.labels[i]
    draw = rng.random()
    if len(state.via_left) and state.via_left[i] > 0:
        assert person is not None
        if person.random() < 1 / 3:
            if person.random() < 0.5:
                xy[i] = bh.sample_waypoint(rng, config, np.array([-10.0, -10.0]))
            return 0.0
        state.via_left[i] = 0
        state.target[i] = state.goal_target[i]
    robot = np.array([config["robot"]["x"], config["robot"]["y"]])

    def anywhere(min_robot: float) -> np.ndarray:
        for _ in range(64):
            point = bh.sample_waypoint(rng, config, np.array([-10.0, -10.0]))
            if np.linalg.norm(point - robot) >= min_robot:
                return point
        return xy[i]

    if label == bh.ADV and draw < 0.3:
        drops = bh.dropoffs(config)
        start = int(rng.integers(len(drops)))
        xy[i] = drops[start] + rng.uniform(-0.2, 0.2, size=2)
        state.dropoff_index[i] = (start + 1) % len(drops)
        state.target[i] = drops[state.dropoff_index[i]]
        return float(rng.uniform(0.0, config["human"]["v_max"] if v_top is None else v_top))
    if label == bh.ADV and draw < 0.5:
        xy[i] = anywhere(1.5)
    elif label == bh.NEU and draw < 0.5:
        xy[i] = anywhere(0.0)
        state.target[i] = bh.sample_waypoint(rng, config, xy[i])
    elif label == bh.COL and draw < 0.3:
        xy[i] = anywhere(1.5)
    return 0.0
