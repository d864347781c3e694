"""Behaviour of the sensors: LiDAR geometry, detection, tracking, skeleton camera, noise levels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from generator.config import load_config
from generator.episodes import PHASES, EpisodeBatch
from generator.release.build.scripted import scripted_episodes
from generator.sensors import gait as gm
from generator.sensors.detection import detect_people
from generator.sensors.lidar import leg_positions, lidar_geometry, scan_legs, window_size
from generator.sensors.pipeline import observe

CONFIG = load_config()
NO_GLANCES = load_config(overrides={"sensors": {"cues": {"glance_rate_per_s": dict.fromkeys(PHASES, 0.0)}}})
ROBOT = np.array([3.0, 2.0, math.pi / 2])


def still_batch(xy: tuple[float, float], yaw: float, frames: int = 40, seed: int = 5) -> EpisodeBatch:
    """One episode of a person standing at ``xy`` facing ``yaw``."""
    e = 1
    return EpisodeBatch(
        labels=np.zeros(e, np.int8), seeds=np.array([seed]), human_xy=np.tile(np.array(xy, float), (e, frames, 1)),
        human_yaw=np.full((e, frames), yaw), human_speed=np.zeros((e, frames)), human_omega=np.zeros((e, frames)),
        actions=np.zeros((e, frames, 2), np.float32),
        target_xy=np.tile(np.array(xy, float) + 2.0 * np.array([math.cos(yaw), math.sin(yaw)]), (e, frames, 1)),
        phase=np.full((e, frames), PHASES.index("explore"), np.int8), robot_pose=ROBOT.copy(), rate_hz=10)


@pytest.fixture(scope="module")
def walking():
    labels = np.repeat([0, 1, 2], 3)
    batch = scripted_episodes(labels, np.arange(9) + 40, CONFIG)
    return batch, observe(batch, CONFIG, (0.0, 0.05, 0.1))


def test_wall_ranges_of_the_static_scan():
    geo = lidar_geometry(CONFIG, ROBOT)
    assert geo.n_beams == 541  # 270 deg at 0.5 deg
    ahead = np.argmin(np.abs(geo.angles[0] - math.pi / 2))
    right = np.argmin(np.abs(geo.angles[0] - 0.0))
    assert geo.wall_range[0, ahead] == pytest.approx(8.0)  # robot at y = 2 in a 10 m long lab
    assert geo.wall_range[0, right] == pytest.approx(3.0)


def test_each_episode_has_its_own_laser_pose():
    moved = ROBOT + np.array([0.5, 1.0, 0.3])
    geo = lidar_geometry(CONFIG, np.stack([ROBOT, moved]))
    alone = lidar_geometry(CONFIG, moved)
    np.testing.assert_array_equal(geo.wall_range[1], alone.wall_range[0])
    np.testing.assert_array_equal(geo.angles[1], alone.angles[0])
    assert not np.array_equal(geo.wall_range[0], geo.wall_range[1])
    # a person standing at the same place relative to each robot is seen at the same range by both
    ahead = 3.0 * np.array([math.cos(moved[2]), math.sin(moved[2])])
    person = np.stack([ROBOT[:2] + np.array([0.0, 3.0]), moved[:2] + ahead])
    yaw = np.array([math.pi / 2, moved[2]])
    g = gm.gait(np.zeros((2, 1)), 1.75, 10, np.zeros(2))
    legs = leg_positions(person[:, None], yaw[:, None], g, CONFIG)
    scan = scan_legs(geo, legs, np.zeros((2, 1, window_size(geo))))
    det = detect_people(geo, scan)
    for e in range(2):
        found = det[e][~np.isnan(det[e][..., 0])]
        assert len(found) and np.linalg.norm(found - person[e], axis=-1).min() < 0.1


def test_scan_returns_the_near_side_of_the_legs():
    batch = still_batch((3.0, 5.0), math.pi / 2, frames=1)
    geo = lidar_geometry(CONFIG, ROBOT)
    g = gm.gait(batch.human_speed, 1.75, 10, np.zeros(1))
    legs = leg_positions(batch.human_xy, batch.human_yaw, g, CONFIG)
    scan = scan_legs(geo, legs, np.zeros((1, 1, window_size(geo))))
    hits = scan.valid & (scan.ranges < geo.wall_range[0][np.clip(scan.index, 0, geo.n_beams - 1)] - 0.1)
    assert hits.sum() >= 4  # both legs, a few beams each at 3 m
    nearest = np.linalg.norm(legs[0, 0] - ROBOT[:2], axis=-1).min() - CONFIG["sensors"]["lidar"]["leg_radius"]
    assert scan.ranges[hits].min() == pytest.approx(nearest, abs=0.01)


def test_detection_lies_on_the_person():
    batch = still_batch((2.0, 6.0), math.atan2(-4.0, 1.0), frames=5)  # facing the robot: both legs seen
    obs_geo = lidar_geometry(CONFIG, ROBOT)
    g = gm.gait(batch.human_speed, 1.75, 10, np.zeros(1))
    legs = leg_positions(batch.human_xy, batch.human_yaw, g, CONFIG)
    scan = scan_legs(obs_geo, legs, np.zeros((1, 5, window_size(obs_geo))))
    det = detect_people(obs_geo, scan)
    found = det[~np.isnan(det[..., 0])]
    assert len(found) == 5  # one person detection per frame
    assert np.linalg.norm(found - np.array([2.0, 6.0]), axis=-1).max() < 0.1


def test_a_hidden_leg_still_gives_a_detection_at_the_other():
    batch = still_batch((2.0, 6.0), math.atan2(4.0, -1.0) + math.pi / 2, frames=3)  # legs in line with the laser
    geo = lidar_geometry(CONFIG, ROBOT)
    g = gm.gait(batch.human_speed, 1.75, 10, np.zeros(1))
    legs = leg_positions(batch.human_xy, batch.human_yaw, g, CONFIG)
    det = detect_people(geo, scan_legs(geo, legs, np.zeros((1, 3, window_size(geo)))))
    found = det[~np.isnan(det[..., 0])]
    assert len(found) == 3
    near_leg = legs[0, 0, np.argmin(np.linalg.norm(legs[0, 0] - ROBOT[:2], axis=-1))]
    assert np.linalg.norm(found - near_leg, axis=-1).max() < 0.05


def test_tracked_position_within_015_m_rms_at_sigma_0(walking):
    batch, obs = walking
    o = obs[0]
    err = np.linalg.norm(o.lidar[..., 3:5] - batch.human_xy, axis=-1)
    assert o.track_valid.mean() > 0.7
    assert np.sqrt(np.mean(err[o.track_valid] ** 2)) < 0.15


def test_tracked_velocity_follows_the_walk(walking):
    batch, obs = walking
    o = obs[0]
    moving = o.track_valid & (batch.human_speed > 0.5)
    moving[:, :50] = False  # let the tracks settle
    speed = np.hypot(o.lidar[..., 6], o.lidar[..., 7])
    assert np.median(np.abs(speed[moving] - batch.human_speed[moving])) < 0.15
    yaw_err = np.angle(np.exp(1j * (o.lidar[..., 5] - batch.human_yaw)))
    assert np.median(np.abs(yaw_err[moving])) < 0.3


def test_person_behind_the_robot_is_not_tracked():
    batch = still_batch((3.0, 0.8), 0.0)  # in the laser's 90 deg blind sector
    o = observe(batch, CONFIG)[0]
    assert not o.track_valid.any()
    assert np.all(o.lidar[..., 3:] == 0)
    assert np.all(o.skeleton == 0)  # and behind the camera
    assert np.allclose(o.lidar[..., :2], ROBOT[:2], atol=0.05)  # odometry is always there


def test_noise_levels_are_paired_and_grow(walking):
    batch, obs = walking
    rms = []
    for o in obs:
        err = np.linalg.norm(o.lidar[..., 3:5] - batch.human_xy, axis=-1)
        rms.append(np.sqrt(np.mean(err[o.track_valid] ** 2)))
    assert rms[0] < rms[1] < rms[2]
    # landmark noise: the same frames are in view at every level, coordinates move by about sigma
    in_view = [o.skeleton[..., 3:132:4].max(-1) > 0 for o in obs]
    assert np.array_equal(in_view[0], in_view[2])
    diff = (obs[2].skeleton - obs[0].skeleton)[in_view[0]][:, :132].reshape(-1, 33, 4)[..., :3]
    assert np.std(diff) == pytest.approx(0.1, rel=0.1)
    odo = obs[2].lidar[..., :2] - obs[0].lidar[..., :2]
    assert np.std(odo) == pytest.approx(0.1, rel=0.1)


def test_sensors_never_read_the_label(walking):
    batch, obs = walking
    relabelled = batch.select(np.arange(batch.n_episodes))
    relabelled.labels = (batch.labels + 1) % 3
    again = observe(relabelled, CONFIG, (0.0,))[0]
    assert np.array_equal(again.lidar, obs[0].lidar)
    assert np.array_equal(again.skeleton, obs[0].skeleton)


def test_an_episode_does_not_depend_on_its_batch(walking):
    batch, obs = walking
    alone = observe(batch.select(np.array([4])), CONFIG, (0.1,))[0]
    assert np.array_equal(alone.lidar[0], obs[2].lidar[4])
    assert np.array_equal(alone.skeleton[0], obs[2].skeleton[4])


def test_gait_cycle_follows_boulic():
    speed = np.full((1, 200), 1.4)
    g = gm.gait(speed, 1.8, 100, np.zeros(1))
    # cycle length 1.346 sqrt(RV) L at H = 1.8 m, v = 1.4 m/s: about 1.5 m, so about 1.07 s per cycle
    assert g.cycle_length[0, 0] == pytest.approx(1.5, abs=0.05)
    t_cycle = np.argmax(g.phase[0] >= 2 * np.pi) / 100
    assert t_cycle == pytest.approx(1.07, abs=0.03)


def test_skeleton_in_camera_frame():
    batch = still_batch((3.0, 5.0), -math.pi / 2)  # 3 m in front of the robot, facing it
    sk = observe(batch, NO_GLANCES)[0].skeleton[0, 5]
    assert np.all(sk[132:] == 0)
    lm = sk[:132].reshape(33, 4)
    nose, l_ank, r_sh, l_sh = lm[0], lm[27], lm[12], lm[11]
    assert nose[3] > 0 and abs(nose[0]) < 0.05 and 2.7 < nose[2] < 3.0  # z forward, face toward the camera
    assert nose[1] < -0.4  # the head is above the 1.1 m camera: y down is negative
    assert l_ank[1] > 0.8  # ankles below the camera
    assert l_sh[0] > r_sh[0]  # facing the camera, the person's left is on the image's right (x right)
    assert np.all((lm[:, 3] >= 0) & (lm[:, 3] <= 1))


def test_face_hidden_from_behind_and_out_of_view_frames_are_zero():
    back = observe(still_batch((3.0, 5.0), math.pi / 2), NO_GLANCES)[0].skeleton[0, 5, :132].reshape(33, 4)
    assert np.all(back[:11, 3] == 0)  # walking away: no face
    assert np.all(back[11:13, 3] > 0)  # shoulders seen from behind
    far = observe(still_batch((3.0, 9.2), 0.0), CONFIG)[0].skeleton  # beyond the 6 m depth range
    assert np.all(far == 0)
    side = observe(still_batch((0.5, 3.0), 0.0), CONFIG)[0].skeleton  # outside the 58 deg field of view
    assert np.all(side == 0)
