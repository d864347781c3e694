"""The pymunk lab: walls and robot stop people, humans ignore each other, batching changes nothing."""

from __future__ import annotations

import numpy as np

from generator.batch import LabBatch
from generator.config import load_config
from generator.world import LabWorld

CONFIG = load_config()


def _drive(world, v, omega, steps):
    xy = None
    for _ in range(steps):
        xy = world.step(np.asarray(v, dtype=float), np.asarray(omega, dtype=float))
    return xy


def test_walls_stop_a_person_at_its_radius():
    world = LabWorld(CONFIG, 4)
    start = np.array([[3.0, 9.0], [5.0, 5.0], [1.0, 5.0], [3.0, 4.0]])
    world.place(np.arange(4), start, np.array([np.pi / 2, 0.0, np.pi, -np.pi / 2]))
    xy = _drive(world, [1.4] * 4, [0.0] * 4, 40)
    r = CONFIG["human"]["radius"]
    assert abs(xy[0, 1] - (10.0 - r)) < 0.03    # top wall
    assert abs(xy[1, 0] - (6.0 - r)) < 0.03     # right wall
    assert abs(xy[2, 0] - r) < 0.03             # left wall
    # walking straight at the robot: stopped at the sum of the radii, never through it
    gap = CONFIG["robot"]["radius"] + r
    assert np.linalg.norm(xy[3] - [3.0, 2.0]) > gap - 0.03
    assert world.in_bounds(xy).all()


def test_humans_pass_through_each_other():
    world = LabWorld(CONFIG, 2)
    world.place(np.arange(2), np.array([[2.0, 6.0], [4.0, 6.0]]), np.array([0.0, np.pi]))
    xy = _drive(world, [1.0, 1.0], [0.0, 0.0], 20)  # 2 m each (less one substep from rest): they swap places
    np.testing.assert_allclose(xy, [[3.975, 6.0], [2.025, 6.0]], atol=1e-9)


def test_heading_integrates_the_yaw_rate():
    world = LabWorld(CONFIG, 1)
    world.place(np.arange(1), np.array([[3.0, 6.0]]), np.array([0.0]))
    _drive(world, [0.0], [1.0], 10)
    assert abs(world.yaw[0] - 1.0) < 1e-9


def test_an_episode_is_the_same_alone_or_in_a_batch():
    labels = np.array([0, 1, 2, 0, 1, 2], dtype=np.int8)
    seeds = np.arange(6) + 40
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, size=(80, 6, 2))
    big = LabBatch(CONFIG, 6)
    big.reset(labels, seeds)
    small = LabBatch(CONFIG, 1)
    small.reset(labels[3:4], seeds[3:4])
    for a in actions:
        big.step(a)
        small.step(a[3:4])
        assert np.array_equal(big.xy[3], small.xy[0])
    assert np.array_equal(big.state.target[3], small.state.target[0])
