"""The skeleton probe's head cues, read from landmarks the sensors synthesise with a known head and torso."""

from __future__ import annotations

import numpy as np

from generator.config import load_world
from generator.release.audit import head_cues
from generator.sensors.gait import gait
from generator.sensors.skeleton import BodyMotion, observe_skeleton

ROBOT = np.array([3.0, 2.0, np.pi / 2])
PERSON = np.array([3.6, 5.0])


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _seen(torso_offset: np.ndarray, head_offset: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Skeletons (E, T, 135) of a person standing 3 m from the robot, torso and head turned by the offsets (rad)
    from the way to the robot; returns them with the head's true angle to the robot and to the torso."""
    e, t = torso_offset.size, head_offset.size
    to_robot = np.arctan2(ROBOT[1] - PERSON[1], ROBOT[0] - PERSON[0])
    torso = np.tile((to_robot + torso_offset)[:, None], (1, t))
    head = torso + head_offset[None, :]
    motion = BodyMotion(xy=np.tile(PERSON, (e, t, 1)), yaw=torso, head_yaw=head, wave=np.zeros((e, t), bool),
                        gait=gait(np.zeros((e, t)), 1.75, 10, np.zeros(e)), t=np.arange(t) / 10)
    skeleton = observe_skeleton(motion, ROBOT, load_world("2.0"), 1.75, np.zeros((2, e, t, 33, 3), np.float32),
                                (0.0,))[0]
    return skeleton, _wrap(head - to_robot), np.broadcast_to(head_offset, (e, t))


def test_the_face_gives_the_head_angle_to_the_robot_and_to_the_torso():
    skeleton, to_robot, to_torso = _seen(np.linspace(-0.6, 0.6, 5), np.linspace(-0.8, 0.8, 33))
    read = head_cues.head_to_robot(skeleton)
    assert np.isfinite(read).all()
    # the camera's x-z plane turns clockwise seen from above: the reading is the lab angle negated
    assert np.degrees(np.abs(_wrap(read + to_robot))).max() < 2.0
    assert np.degrees(np.abs(head_cues.head_minus_torso(skeleton) - to_torso)).max() < 0.5


def test_looking_at_the_robot_is_a_face_within_20_degrees_of_it():
    skeleton, to_robot, _ = _seen(np.zeros(1), np.radians(np.array([-60.0, -30.0, -10.0, 0.0, 12.0, 35.0])))
    np.testing.assert_array_equal(head_cues.looking_at_robot(skeleton)[0], np.abs(to_robot[0]) < np.radians(20))


def test_a_frame_without_a_person_has_no_head():
    empty = np.zeros((2, 135), np.float32)
    assert np.isnan(head_cues.head_to_robot(empty)).all() and not head_cues.looking_at_robot(empty).any()
    assert (head_cues.face_visibility(empty) == 0).all()
