"""The lab as a pymunk world: four walls, the stationary robot disc and any number of humans.

All humans of a batch live in one :class:`pymunk.Space`. A shared collision group keeps them
from colliding with each other (each episode is alone in its lab), while each still collides
with the walls and the robot disc. Body state goes in and out through :mod:`pymunk.batch`, so
one control step of ``E`` humans costs a handful of C calls, not ``E`` Python round trips.

Humans are unicycles: the caller gives each a forward speed ``v`` and yaw rate ``omega``; the
heading is integrated here (bodies have infinite moment and frictionless shapes, so contacts
never turn them) and the translational velocity is driven to ``v * (cos yaw, sin yaw)`` at
every physics substep by a force, so the contact solver still has the last word: walls and the
robot disc stop or slide the person as a solid disc.

Collisions between humans of different episodes never happen and contacts only ever involve one
human and static geometry, so an episode's trajectory does not depend on which other episodes
share its space (``tests/generator/test_world.py`` checks this bit for bit).

A world whose robot stands elsewhere in each episode (the 3.0 layout, :mod:`generator.layout`)
gets one static robot disc per episode (:meth:`LabWorld.place_robots`); a begin-contact handler
drops every contact between a human and another episode's robot, so each person still meets only
its own robot.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pymunk
import pymunk.batch as pb

_HUMAN_GROUP = 1  # shapes in one non-zero group never collide with each other
_HUMAN_TYPE, _ROBOT_TYPE = 1, 2  # collision types of the per-episode robots' contact filter
_POSE_FIELDS = pb.BodyFields.BODY_ID | pb.BodyFields.POSITION
_SET_POS_FIELDS = pb.BodyFields.POSITION | pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY


class LabWorld:
    """``n`` humans in one lab (config sections ``world``, ``robot``, ``human``, ``rates``).

    Args:
        config: a validated config from :func:`generator.config.load_config`.
        n: number of humans (one per episode of the batch).
    """

    def __init__(self, config: dict[str, Any], n: int) -> None:
        world, robot, human, rates = config["world"], config["robot"], config["human"], config["rates"]
        self.n = int(n)
        self.width = float(world["lab_width"])
        self.length = float(world["lab_length"])
        self.robot_xy = np.array([robot["x"], robot["y"]], dtype=np.float64)
        self.robot_yaw = float(robot["yaw"])
        self.robot_radius = float(robot["radius"])
        self.human_radius = float(human["radius"])
        self.mass = float(human["mass"])
        self.dt = 1.0 / rates["control_hz"]
        self.substeps = int(rates["physics_substeps"])
        self.dt_sub = self.dt / self.substeps

        space = pymunk.Space()
        space.iterations = 10
        half = world["wall_thickness"] / 2.0
        w, length = self.width, self.length
        # Segment walls whose inner face lies exactly on the lab boundary.
        for a, b in (((-half, -half), (w + half, -half)), ((w + half, -half), (w + half, length + half)),
                     ((w + half, length + half), (-half, length + half)), ((-half, length + half), (-half, -half))):
            wall = pymunk.Segment(space.static_body, a, b, half)
            wall.friction = 0.0
            wall.elasticity = 0.0
            space.add(wall)
        self._disc = pymunk.Circle(space.static_body, self.robot_radius, tuple(self.robot_xy))
        self._disc.friction = 0.0
        self._disc.elasticity = 0.0
        space.add(self._disc)
        self._robot_bodies: list[pymunk.Body] = []
        self._episode_of: dict[pymunk.Shape, int] = {}

        self._bodies: list[pymunk.Body] = []
        for _ in range(self.n):
            body = pymunk.Body(self.mass, float("inf"))
            shape = pymunk.Circle(body, self.human_radius)
            shape.friction = 0.0
            shape.elasticity = 0.0
            shape.filter = pymunk.ShapeFilter(group=_HUMAN_GROUP)
            space.add(body, shape)
            self._bodies.append(body)
        self.space = space
        self._index_records()
        self.yaw = np.zeros(self.n)

    def place_robots(self, robot_xy: np.ndarray) -> None:
        """Give every episode its own robot disc at ``robot_xy`` (n, 2) instead of the config's one.

        Called at reset by a world with a layout drawn per episode. The first call replaces the shared
        disc by ``n`` static discs (each human collides only with its own: other pairs are dropped at
        first contact); later calls move them.
        """
        robot_xy = np.asarray(robot_xy, dtype=np.float64).reshape(self.n, 2)
        if not self._robot_bodies:
            self.space.remove(self._disc)
            for i, body in enumerate(self._bodies):
                for shape in body.shapes:
                    shape.collision_type = _HUMAN_TYPE
                    self._episode_of[shape] = i
                robot = pymunk.Body(body_type=pymunk.Body.STATIC)
                disc = pymunk.Circle(robot, self.robot_radius)
                disc.friction = 0.0
                disc.elasticity = 0.0
                disc.collision_type = _ROBOT_TYPE
                self._episode_of[disc] = i
                self.space.add(robot, disc)
                self._robot_bodies.append(robot)
            self.space.on_collision(_HUMAN_TYPE, _ROBOT_TYPE, begin=self._own_robot_only)
            self._index_records()
        for body, xy in zip(self._robot_bodies, robot_xy, strict=True):
            body.position = (float(xy[0]), float(xy[1]))
            self.space.reindex_shapes_for_body(body)
        self.robot_xy = robot_xy.copy()

    def _own_robot_only(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        a, b = arbiter.shapes
        if self._episode_of.get(a) != self._episode_of.get(b):
            arbiter.process_collision = False  # another episode's robot: ignored until they separate

    def _index_records(self) -> None:
        """Where each human's record sits in :mod:`pymunk.batch`'s native order (static bodies included)."""
        space = self.space

        # Record order of pymunk.batch (native iteration order; the space's static body is in it).
        buf = pb.Buffer()
        pb.get_space_bodies(space, pb.BodyFields.BODY_ID, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp).copy()
        where = {int(body_id): row for row, body_id in enumerate(ids)}
        self._rows = np.array([where[b.id] for b in self._bodies], dtype=np.intp)
        self._n_records = len(ids)
        self._get_buf = pb.Buffer()

        self._force = np.zeros((self._n_records, pb.get_body_layout(pb.BodyFields.FORCE).float_stride))
        self._force_buf = pb.Buffer()
        self._force_buf.set_float_buf(self._force)
        self._mass_per_dt = self.mass / self.dt_sub

        pose_layout = pb.get_body_layout(_POSE_FIELDS)
        self._pose_stride = pose_layout.float_stride
        self._pose_off = pose_layout[pb.BodyFields.POSITION][0]

        set_layout = pb.get_body_layout(_SET_POS_FIELDS)
        self._set_layout = set_layout

    def positions(self) -> np.ndarray:
        """(n, 2) current human positions in the lab frame (m), a fresh array."""
        self._get_buf.clear()
        pb.get_space_bodies(self.space, _POSE_FIELDS, self._get_buf)
        flat = np.frombuffer(self._get_buf.float_buf(), dtype=np.float64)
        records = flat.reshape(self._n_records, self._pose_stride)
        return records[self._rows, self._pose_off:self._pose_off + 2].copy()

    def place(self, index: np.ndarray, xy: np.ndarray, yaw: np.ndarray) -> None:
        """Put humans ``index`` at ``xy`` (k, 2) with heading ``yaw`` (k,), at rest."""
        index = np.asarray(index, dtype=np.intp)
        current = self.positions()
        current[index] = xy
        layout = self._set_layout
        records = np.zeros((self._n_records, layout.float_stride))
        pos = layout[pb.BodyFields.POSITION][0]
        records[self._rows, pos:pos + 2] = current
        # Velocities of the others are re-imposed at the next step anyway.
        buf = pb.Buffer()
        buf.set_float_buf(records)
        pb.set_space_bodies(self.space, _SET_POS_FIELDS, buf)
        self.yaw[index] = yaw
        for i in index:  # the spatial index must learn the new positions before the next query
            self.space.reindex_shapes_for_body(self._bodies[int(i)])

    def step(self, v: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """Advance one control step with speeds ``v`` (n,) and yaw rates ``omega`` (n,); return positions."""
        rows = self._rows
        for _ in range(self.substeps):
            # A force that brings the velocity to the command in one substep; the contact solver
            # then removes what walls or the robot forbid. (Setting the velocity directly would
            # skip the solver: Chipmunk integrates positions before it solves contacts.)
            self._get_buf.clear()
            pb.get_space_bodies(self.space, pb.BodyFields.VELOCITY, self._get_buf)
            current = np.frombuffer(self._get_buf.float_buf(), dtype=np.float64).reshape(self._n_records, 2)[rows]
            force = self._force
            force[rows, 0] = self._mass_per_dt * (v * np.cos(self.yaw) - current[:, 0])
            force[rows, 1] = self._mass_per_dt * (v * np.sin(self.yaw) - current[:, 1])
            pb.set_space_bodies(self.space, pb.BodyFields.FORCE, self._force_buf)
            self.space.step(self.dt_sub)
            self.yaw = self.yaw + omega * self.dt_sub
        self.yaw = np.arctan2(np.sin(self.yaw), np.cos(self.yaw))
        return self.positions()

    def in_bounds(self, xy: np.ndarray) -> np.ndarray:
        """(n,) bool: centre inside the lab's inner boundary."""
        return (xy[:, 0] >= 0.0) & (xy[:, 0] <= self.width) & (xy[:, 1] >= 0.0) & (xy[:, 1] <= self.length)
