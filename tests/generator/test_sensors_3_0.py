"""The 3.0 sensors: a head that turns before the body, glances at each person's own rate, a pose
estimator whose errors grow with distance, guessed hidden landmarks; and 1.0 / 2.0 left as they were."""

from __future__ import annotations

import hashlib
import math

import numpy as np
import pytest

from generator.config import load_config, load_world
from generator.episodes import PHASES, EpisodeBatch
from generator.errors import GeneratorError
from generator.release.audit.head_cues import head_minus_torso, head_to_robot, looking_at_robot
from generator.release.build.scripted import scripted_episodes
from generator.sensors import noise
from generator.sensors.estimator import jitter_std, offset_std
from generator.sensors.gaze import body_onsets, glance_frames, person_head, planned_targets, target_changes, turn_leads
from generator.sensors.pipeline import observe

WORLD = load_world("3.0")
ROBOT = np.array([3.0, 2.0, math.pi / 2])
RATE = 10
# sha256 of the sensors' output on six scripted episodes at the three noise levels, computed at main 9fe5efa
# before the 3.0 sensors existed: 1.0 and 2.0 must keep them bit for bit.
GOLDEN = {"default": "2a78802873f8656a15188db3aa11931c5badcf1617d0ee9638eb04ff5838380f",
          "2.0": "798a13d54e4ab8509c3cd765b2ce140410a5d0071a1263390ad8778c9bc1ec1a"}


def with_rates(batch: EpisodeBatch, rates) -> EpisodeBatch:
    """``batch`` with per-person glance rates, as the 3.0 recorder sets them."""
    batch.glance_rate_per_s = np.broadcast_to(np.asarray(rates, float), (batch.n_episodes,)).copy()
    return batch


def path_batch(xy: np.ndarray, yaw: np.ndarray, speed: np.ndarray, omega: np.ndarray, target: np.ndarray,
               seeds: np.ndarray) -> EpisodeBatch:
    """Episodes along given (E, T) paths."""
    e, t = yaw.shape
    return EpisodeBatch(labels=np.zeros(e, np.int8), seeds=seeds, human_xy=xy, human_yaw=yaw, human_speed=speed,
                        human_omega=omega, actions=np.zeros((e, t, 2), np.float32), target_xy=target,
                        phase=np.full((e, t), PHASES.index("explore"), np.int8), robot_pose=ROBOT.copy(), rate_hz=RATE)


def one_turn(seeds: np.ndarray, change: int = 40, stop: int = 0, frames: int = 100) -> EpisodeBatch:
    """People walking +x at 1 m/s to (4.5, 5), then turning left toward (4.5, 9).

    The target changes at frame ``change`` (on arrival); the body starts turning there, or after
    standing still for ``stop`` frames.
    """
    e = len(seeds)
    speed = np.ones((e, frames))
    omega = np.zeros((e, frames))
    speed[:, change: change + stop] = 0.0
    turn = change + stop
    omega[:, turn: turn + 10] = np.pi / 2  # a 90 degree turn in 1 s
    yaw = np.cumsum(omega, axis=1) / RATE - omega / RATE  # the heading at frame f integrates omega up to f - 1
    xy = np.zeros((e, frames, 2))
    xy[:, 0] = (0.5, 5.0)
    for f in range(1, frames):
        xy[:, f] = xy[:, f - 1] + speed[:, f - 1, None] / RATE * np.stack([np.cos(yaw[:, f - 1]),
                                                                          np.sin(yaw[:, f - 1])], -1)
    target = np.zeros((e, frames, 2))
    target[:, :change] = (4.5, 5.0)
    target[:, change:] = (4.5, 9.0)
    return path_batch(xy, yaw, speed, omega, target, seeds)


def head_of(batch: EpisodeBatch, config=WORLD, glance=None) -> np.ndarray:
    """(E, T) head yaw relative to the torso, by the 3.0 head."""
    t = batch.n_frames
    planned = planned_targets(batch.target_xy, batch.human_speed, batch.human_omega,
                              noise.normals(batch.seeds, noise.STREAMS["leads"], (t,)), config, RATE)
    glance = np.zeros((batch.n_episodes, t), bool) if glance is None else glance
    return person_head(batch.human_xy, batch.human_yaw, planned, glance, ROBOT[:2], config, RATE) - batch.human_yaw


def first_lead_frames(seeds: np.ndarray) -> np.ndarray:
    """(E,) the lead (frames) each episode draws for its first change of target."""
    draws = noise.normals(seeds, noise.STREAMS["leads"], (1,))[:, 0]
    return np.rint(turn_leads(draws, WORLD) * RATE).astype(int)


def test_leads_are_lognormal_around_0_8_s_within_0_2_to_1_5():
    leads = turn_leads(np.random.default_rng(0).standard_normal(20_000), WORLD)
    assert np.median(leads) == pytest.approx(0.8, abs=0.02)
    assert leads.min() == 0.2 and leads.max() == 1.5  # clipped: the tails reach both ends
    assert 0.2 < np.percentile(leads, 10) < 0.65 < 1.0 < np.percentile(leads, 90) < 1.5


def test_the_head_turns_to_the_next_target_the_drawn_lead_before_the_body():
    seeds = np.arange(12) + 300
    batch = one_turn(seeds)
    assert [list(c) for c in target_changes(batch.target_xy)] == [[40]] * 12
    onsets = body_onsets(target_changes(batch.target_xy), batch.human_speed, batch.human_omega)
    assert [int(o[0]) for o in onsets] == [40] * 12  # the body acts at the change
    head = head_of(batch)
    lead = first_lead_frames(seeds)
    assert len(set(lead)) > 3  # drawn per person (per turn)
    turned = np.abs(head) > np.radians(3)
    first = np.argmax(turned, axis=1)
    assert np.array_equal(first, 40 - lead)  # the head leaves the walking direction exactly the lead before
    assert (head[np.arange(12), 40 - lead] > 0).all()  # ... to the left, toward the next target
    assert (head[:, 40] > np.radians(15)).all()  # well turned when the body starts (the 0.2 s lag: a finite rate)
    step = np.abs(np.diff(head, axis=1)).max()
    assert step < np.radians(40)  # no instant jump to the 75 deg the command asks for


def test_the_head_leads_a_pause_end_not_the_arrival():
    seeds = np.arange(8) + 500
    batch = one_turn(seeds, change=40, stop=20)  # arrives at frame 40, stands 2 s, turns at 60
    onsets = body_onsets(target_changes(batch.target_xy), batch.human_speed, batch.human_omega)
    assert [int(o[0]) for o in onsets] == [60] * 8
    head = head_of(batch)
    lead = first_lead_frames(seeds)
    first = np.argmax(np.abs(head) > np.radians(3), axis=1)
    assert np.array_equal(first, 60 - lead)
    # while it stands at the reached target, before the switch, the head looks along the body
    assert np.abs(head[:, 41:50]).max() < np.radians(1)


def test_without_anticipation_the_head_follows_the_current_target():
    batch = one_turn(np.arange(4) + 300)
    off = load_world("3.0", {"sensors": {"cues": {"anticipation": {"enabled": False}}}})
    # without anticipation the pipeline hands the recorded targets to the head as they are
    head = person_head(batch.human_xy, batch.human_yaw, batch.target_xy, np.zeros((4, 100), bool), ROBOT[:2], off,
                       RATE) - batch.human_yaw
    assert (np.argmax(np.abs(head) > np.radians(3), axis=1) == 40).all()


def test_glances_follow_the_persons_own_rate():
    e, t = 400, 600
    rates = np.repeat([0.0, 0.15, 0.3, 0.8], e // 4)
    uniforms = np.random.default_rng(1).random((2, e, t))
    glance = glance_frames(rates, uniforms, WORLD, RATE)
    share = glance.reshape(4, -1).mean(1)
    # a Poisson process of onsets with durations uniform in 0.3-1.0 s (mean 0.65 s) covers 1 - exp(-r * 0.65)
    assert share[0] == 0.0
    assert share[1:] == pytest.approx(1 - np.exp(-rates[e // 4:: e // 4] * 0.65), abs=0.02)
    starts = glance[:, 1:] & ~glance[:, :-1]
    runs = np.diff(np.flatnonzero(np.diff(np.r_[0, glance[-1].astype(int), 0])))[::2]
    assert runs.min() >= 3 and starts.sum() > 0  # no glance shorter than 0.3 s


def test_the_measured_share_looking_at_the_robot_grows_with_the_rate():
    shares = []
    for rate in (0.0, 0.5, 2.0):
        batch = with_rates(standing(3.0, turned=math.radians(45), episodes=6, frames=600), rate)
        sk = observe(batch, WORLD)[0].skeleton  # facing 45 deg away from the robot: only a glance looks at it
        shares.append(looking_at_robot(sk).mean())
    assert shares[0] < 0.05
    assert shares[0] + 0.15 < shares[1] < shares[2] - 0.2


def standing(distance: float, turned: float = 0.0, frames: int = 300, episodes: int = 4) -> EpisodeBatch:
    """People standing ``distance`` in front of the robot, turned ``turned`` (rad) from facing it."""
    xy = np.tile([3.0, 2.0 + distance], (episodes, frames, 1))
    yaw = np.full((episodes, frames), -math.pi / 2 + turned)
    zeros = np.zeros((episodes, frames))
    target = xy + np.stack([np.cos(yaw), np.sin(yaw)], -1) * 2.0
    return with_rates(path_batch(xy, yaw, zeros, zeros.copy(), target, np.arange(episodes) + 40), 0.0)


EXACT = load_world("3.0", {"sensors": {"camera": {"landmark_noise": 0.0, "estimator": {
    "jitter_per_m": 0.0, "offset_per_m2": 0.0, "head_yaw_deg_per_m": 0.0, "occluded_noise": 0.0,
    "visibility_noise": 0.0}}}})


def errors_at(distance: float, turned: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Landmark coordinates minus the exact ones (E, T, 33, 3), visibility (E, T, 33), exact frames (E, T, 135)."""
    batch = standing(distance, turned)
    noisy, exact = observe(batch, WORLD)[0].skeleton, observe(batch, EXACT)[0].skeleton
    lm, ex = noisy[..., :132].reshape(*noisy.shape[:2], 33, 4), exact[..., :132].reshape(*noisy.shape[:2], 33, 4)
    return lm[..., :3] - ex[..., :3], lm[..., 3], exact


def test_landmark_noise_grows_with_distance_as_the_config_says():
    torso = [11, 12, 23, 24]
    stds = {}
    for d in (1.5, 5.0):
        err, _, _ = errors_at(d)
        stds[d] = err[..., torso, :].std()
        expected = math.hypot(float(jitter_std(np.array(d), WORLD)), float(offset_std(np.array(d), WORLD)))
        assert stds[d] == pytest.approx(expected, rel=0.1)
    assert stds[5.0] > 2 * stds[1.5]
    assert 0.02 < stds[5.0] < 0.06  # a few cm at 5 m


def test_head_yaw_read_from_the_face_errs_10_to_15_degrees_at_5_m():
    batch = standing(5.0, episodes=8, frames=600)
    sk = observe(batch, WORLD)[0].skeleton
    exact = observe(batch, EXACT)[0].skeleton
    err = np.degrees(np.angle(np.exp(1j * (head_to_robot(sk) - head_to_robot(exact)))))
    assert 10.0 <= np.sqrt(np.mean(err**2)) <= 15.0
    near = standing(1.5, episodes=8, frames=600)
    err_near = np.degrees(np.angle(np.exp(1j * (head_to_robot(observe(near, WORLD)[0].skeleton)
                                                - head_to_robot(observe(near, EXACT)[0].skeleton)))))
    assert np.sqrt(np.mean(err_near**2)) < 0.75 * np.sqrt(np.mean(err**2))


def test_hidden_landmarks_get_low_visibility_and_a_large_error():
    err, vis, exact = errors_at(3.0, turned=math.pi)  # seen from behind: the face is hidden
    # nose, eyes and mouth face backwards (the ears, side-on, show now and then as the estimated head turns)
    face, shoulders = [0, 1, 2, 3, 4, 5, 6, 9, 10], [11, 12]
    occluded = EXACT["sensors"]["camera"]["estimator"]["occluded_visibility"]
    assert (exact[..., 3:44:4] == np.float32(occluded)).all()  # hidden: without noise every face score is the low mean
    assert 0.05 < vis[..., face].mean() < 0.25 and vis[..., face].max() < 0.45  # a low score, not a 0/1 flag
    assert (vis[..., face] > 0).mean() > 0.9
    assert vis[..., shoulders].mean() > 0.6 and (vis[..., shoulders] > 0.5).mean() > 0.98  # seen: a high score
    assert err[..., face, :].std() == pytest.approx(0.15, rel=0.15)  # guessed: off by about occluded_noise
    assert err[..., shoulders, :].std() < 0.04
    # out of the image: standing 1 m away, the feet are below the field of view
    _, vis_near, exact_near = errors_at(1.0)
    feet = [27, 28, 29, 30, 31, 32]
    assert (exact_near[..., 3:132:4][..., feet] == np.float32(occluded)).all()
    assert vis_near[..., feet].max() < 0.45 and vis_near[..., feet].mean() > 0.05


def test_the_camera_sees_people_from_spawn():
    far = standing(7.4)  # the far end of the spawn region, beyond 2.0's 6 m
    sk = observe(far, WORLD)[0].skeleton
    assert (sk[..., 3:132:4].max(-1) > 0).all()
    assert (observe(far, load_world("2.0"))[0].skeleton == 0).all()


def test_the_head_never_reaches_the_lidar():
    labels = np.repeat([0, 1, 2], 2)
    base = scripted_episodes(labels, np.arange(6) + 60, WORLD)
    still = observe(with_rates(base.select(np.arange(6)), 0.0), WORLD)[0]
    busy = observe(with_rates(base.select(np.arange(6)), 3.0), WORLD)[0]
    plain = observe(with_rates(base.select(np.arange(6)), 3.0),
                    load_world("3.0", {"sensors": {"cues": {"anticipation": {"enabled": False}}}}))[0]
    for other in (busy, plain):
        assert np.array_equal(other.lidar, still.lidar) and np.array_equal(other.track_valid, still.track_valid)
    assert not np.array_equal(busy.skeleton, still.skeleton)
    assert not np.array_equal(busy.skeleton, plain.skeleton)


def test_the_3_0_sensors_never_read_the_label():
    base = with_rates(scripted_episodes(np.repeat([0, 1, 2], 2), np.arange(6) + 80, WORLD), [0.1, 0.2, 0.5, 1, 0, 2])
    obs = observe(base, WORLD)[0]
    relabelled = with_rates(base.select(np.arange(6)), base.glance_rate_per_s)
    relabelled.labels = (base.labels + 1) % 3
    again = observe(relabelled, WORLD)[0]
    assert np.array_equal(again.lidar, obs.lidar) and np.array_equal(again.skeleton, obs.skeleton)


def test_an_episode_does_not_depend_on_its_batch_in_3_0():
    base = with_rates(scripted_episodes(np.repeat([0, 1, 2], 2), np.arange(6) + 80, WORLD), [0.1, 0.2, 0.5, 1, 0, 2])
    obs = observe(base, WORLD, (0.0, 0.1))
    alone = observe(with_rates(base.select(np.array([3])), [1.0]), WORLD, (0.0, 0.1))[1]  # the head pans on sigma 0
    assert np.array_equal(alone.skeleton[0], obs[1].skeleton[3]) and np.array_equal(alone.lidar[0], obs[1].lidar[3])


def test_person_rates_are_required_and_checked():
    batch = scripted_episodes(np.array([0, 1]), np.array([1, 2]), WORLD)
    batch.glance_rate_per_s = None  # a recorder that draws no rates
    with pytest.raises(GeneratorError, match="glance_rate_per_s"):
        observe(batch, WORLD)
    with pytest.raises(GeneratorError, match="one finite rate >= 0 per episode"):
        observe(with_rates(batch, [-1.0, 0.2]), WORLD)


def test_head_cues_read_a_turned_head():
    batch = standing(3.0)
    sk = observe(batch, EXACT)[0].skeleton
    assert np.abs(head_to_robot(sk)).max() < np.radians(1) and looking_at_robot(sk).all()
    # a head turned 30 deg to the person's left reads +30 deg from the torso
    batch.target_xy = batch.human_xy + np.array([math.cos(-math.pi / 2 + math.pi / 6),
                                                 math.sin(-math.pi / 2 + math.pi / 6)]) * 3.0
    exact_turned = load_world("3.0", {"sensors": {"camera": EXACT["sensors"]["camera"],
                                                  "cues": {"per_person_glances": False}}})
    sk = observe(batch, exact_turned)[0].skeleton
    assert head_minus_torso(sk)[:, 50:] == pytest.approx(math.pi / 6, abs=np.radians(1))
    assert not looking_at_robot(sk)[:, 50:].any()


@pytest.mark.parametrize("world", ["default", "2.0"])
def test_1_0_and_2_0_sensors_are_unchanged(world):
    config = load_world(world)
    assert not config["sensors"]["camera"]["estimator"]["enabled"]
    batch = scripted_episodes(np.repeat([0, 1, 2], 2), np.arange(6) + 70, config)
    digest = hashlib.sha256()
    for o in observe(batch, config, (0.0, 0.05, 0.1)):
        for a in (o.lidar, o.track_valid, o.skeleton):
            digest.update(np.ascontiguousarray(a).tobytes())
    assert digest.hexdigest() == GOLDEN[world]


def test_new_sensor_keys_are_validated():
    from generator.errors import ConfigError

    with pytest.raises(ConfigError, match="glance"):
        load_config(overrides={"sensors": {"cues": {"glance_min_s": 2.0, "glance_max_s": 1.0}}})
    with pytest.raises(ConfigError, match=r"'sensors\.cues\.anticipation\.lead_log_sigma' must be in"):
        load_config(overrides={"sensors": {"cues": {"anticipation": {"lead_log_sigma": 5.0}}}})
    with pytest.raises(ConfigError, match="must be a boolean"):
        load_config(overrides={"sensors": {"camera": {"estimator": {"enabled": "yes"}}}})


def test_a_3_0_release_carries_the_3_0_sensors_and_says_so(tmp_path, monkeypatch):
    import dataclasses

    import pyarrow.parquet as pq

    from generator.release import ReleaseOptions
    from generator.release.build import writer
    from generator.release.versions import preset

    small = dataclasses.replace(preset("mini", 1), config="3.0")
    monkeypatch.setattr(writer, "preset", lambda *args, **kwargs: small)
    root = writer.build_release("mini", tmp_path, ReleaseOptions(workers=1, progress=False))
    card = (root / "DATACARD.md").read_text()
    for words in ("| pose estimator |", "| head ahead of the body |", "| glances, per person |",
                  "seen through the errors of an RGB pose estimator", "turns toward the next target a drawn lead"):
        assert words in card
    table = pq.read_table(root / "train" / "skeleton.parquet")
    values = np.stack([table.column(f"k{i:03d}").to_numpy() for i in range(132)], axis=1).reshape(-1, 33, 4)
    person = values[..., 3].max(axis=1) > 0
    vis = values[person][..., 3]
    assert (vis > 0).mean() > 0.99 and ((vis > 0.02) & (vis < 0.45)).mean() > 0.05  # guessed landmarks: low, not 0
    assert len(np.unique(vis.round(3))) > 100  # a score, not a handful of geometric values
    assert (table.num_columns - 5) == 135  # the 135-column skeleton format
