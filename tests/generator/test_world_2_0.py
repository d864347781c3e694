"""The 2.0 world: named world configs, shared routes, preferred speeds, pauses, the panning head and
the skeleton all-zero rule; and that the default world (release 1.0) is untouched by them."""

from __future__ import annotations

import numpy as np
import pytest

from generator.agents.evaluate import evaluate_agents, world_bar_failures
from generator.agents.scripted import scripted_policies
from generator.batch import LabBatch
from generator.config import config_digest, load_config, load_world, world_names
from generator.episodes import INTENTS
from generator.errors import ConfigError
from generator.recorder import simulate
from generator.sensors.gait import gait
from generator.sensors.head import head_pan
from generator.sensors.pipeline import observe
from generator.sensors.skeleton import BodyMotion, observe_skeleton

WORLD = load_world("2.0")
DIGEST_1_0 = "6a0f98ed3a99572495a053d34695d42732823e4516185123fc7758cc8bf99795"  # manifest of release 1.0


def test_named_worlds_load_and_the_default_keeps_the_1_0_digest():
    assert {"default", "2.0"} <= set(world_names())
    assert config_digest(load_world("default")) == DIGEST_1_0 == config_digest(load_config())
    assert config_digest(WORLD) != DIGEST_1_0
    # a key added after 1.0 counts in the digest as soon as it leaves its default
    assert config_digest(load_config(overrides={"behaviours": {"pause": {"probability": 0.1}}})) != DIGEST_1_0
    with pytest.raises(ConfigError, match=r"unknown world config '2\.1'.*Did you mean '2\.0'"):
        load_world("2.1")


def test_new_keys_are_validated_like_the_others():
    with pytest.raises(ConfigError, match=r"'behaviours\.pause\.probability' must be in"):
        load_config(overrides={"behaviours": {"pause": {"probability": 1.5}}})
    with pytest.raises(ConfigError, match="preferred_speed_min / _max"):
        load_config(overrides={"human": {"preferred_speed_min": 1.5, "preferred_speed_max": 1.0}})
    with pytest.raises(ConfigError, match="via_region"):
        load_config(overrides={"behaviours": {"route": {"via_region": [1.0, 9.0, 4.0, 7.0]}}})


def test_every_class_starts_through_the_shared_via_region_at_its_own_speed():
    n = 60
    batch = LabBatch(WORLD, n)
    batch.reset(np.repeat([0, 1, 2], n // 3).astype(np.int8), np.arange(n) + 100)
    x0, x1, y0, y1 = WORLD["behaviours"]["route"]["via_region"]
    target = batch.state.target
    assert (batch.state.via_left >= 1).all()
    assert ((target[:, 0] >= x0) & (target[:, 0] <= x1) & (target[:, 1] >= y0) & (target[:, 1] <= y1)).all()
    human = WORLD["human"]
    assert (batch.v_top >= human["preferred_speed_min"]).all() and (batch.v_top <= human["preferred_speed_max"]).all()
    assert batch.v_top.std() > 0.1  # drawn per person
    default = LabBatch(load_config(), 3)
    default.reset(np.array([0, 1, 2], np.int8), np.arange(3))
    assert (default.v_top == 1.4).all() and (default.state.via_left == 0).all()  # 1.0: no route, one speed


def test_people_walk_at_their_preferred_speed_and_pause():
    config = load_world("2.0", overrides={"behaviours": {"pause": {"probability": 1.0, "min_s": 2.0, "max_s": 2.0}}})
    labels, seeds = np.full(6, 2), np.arange(6) + 7
    batch, _ = simulate(labels, seeds, config=config, policies=scripted_policies(config))
    top = LabBatch(config, 6)
    top.reset(labels.astype(np.int8), seeds)
    assert np.allclose(batch.human_speed.max(axis=1), top.v_top, atol=0.02)  # nobody walks faster than their own pace
    # every via point or waypoint is followed by a 2 s stop: long runs of standing still
    still = batch.human_speed < 0.05
    runs = [np.diff(np.flatnonzero(np.diff(np.r_[0, row.astype(int), 0]))).max() for row in still]
    assert min(runs) >= 15


def test_head_pan_follows_the_track_within_its_limits_and_rate():
    robot = np.array([3.0, 2.0, np.pi / 2])
    t = 40
    xy = np.zeros((2, t, 2))
    xy[0] = (1.0, 4.0)   # 45 deg to the left of the heading
    xy[1] = (6.0, 1.0)   # behind to the right: beyond the pan limit
    valid = np.ones((2, t), bool)
    valid[:, 30:] = False
    xy[:, 30:] = (3.0, 9.0)  # ignored while the track is not valid
    pan = head_pan(xy, valid, robot, WORLD, 10)
    step = np.radians(WORLD["sensors"]["camera"]["pan_rate_deg_s"]) / 10
    assert pan[0, 0] == 0.0 and np.abs(np.diff(pan, axis=1)).max() <= step + 1e-12
    assert pan[0, 29] == pytest.approx(np.pi / 4)
    assert pan[1, 29] == pytest.approx(-np.radians(WORLD["sensors"]["camera"]["pan_limit_deg"]))
    assert (pan[:, 31:] == pan[:, 30:31]).all()  # holds while the track is lost


def _standing(xy: np.ndarray, yaw: np.ndarray) -> BodyMotion:
    e, t = yaw.shape
    return BodyMotion(xy=xy, yaw=yaw, head_yaw=yaw, wave=np.zeros((e, t), bool),
                      gait=gait(np.zeros((e, t)), 1.75, 10, np.zeros(e)), t=np.arange(t) / 10)


def test_a_frame_with_a_person_has_a_visible_landmark():
    """Issue 10 part 8: 1.0 wrote landmark coordinates with every visibility 0; 2.0 writes such frames as zeros."""
    # people on a grid at the right edge of the field of view, turned every way: some show only
    # the far side of their torso to the camera
    xs, ys, yaws = np.linspace(3.5, 6.0, 11), np.linspace(3.0, 8.0, 11), np.linspace(-np.pi, np.pi, 24, endpoint=False)
    grid = np.array([(x, y, a) for x in xs for y in ys for a in yaws])
    xy, yaw = grid[None, :, :2], grid[None, :, 2]
    robot = np.array([3.0, 2.0, np.pi / 2])
    jitter = np.zeros((2, 1, len(grid), 33, 3), np.float32)

    def flawed_frames(config):
        frame = observe_skeleton(_standing(xy, yaw), robot, config, 1.75, jitter, (0.0,))[0][0]
        coords = np.abs(frame[:, :132].reshape(-1, 33, 4)[..., :3]).sum(axis=(1, 2)) > 0
        vis = frame[:, 3:132:4].max(axis=1) > 0
        return int((coords & ~vis).sum()), int(vis.sum())

    old_flawed, old_seen = flawed_frames(load_config())
    fixed = load_config(overrides={"sensors": {"camera": {"torso_needs_visibility": True}}})
    new_flawed, new_seen = flawed_frames(fixed)
    assert old_flawed > 0  # the 1.0 rule (kept so that 1.0 regenerates byte for byte)
    assert new_flawed == 0 and new_seen > 0.9 * old_seen


def test_2_0_episodes_obey_the_all_zero_rule_and_the_world_bars():
    labels, seeds = np.repeat([0, 1, 2], 6), np.arange(18) + 40
    batch, _ = simulate(labels, seeds, config=WORLD, policies=scripted_policies(WORLD, noise=0.15))
    skeleton = observe(batch, WORLD, (0.0,))[0].skeleton
    lm = skeleton[..., :132].reshape(*skeleton.shape[:2], 33, 4)
    has_coords = np.abs(lm[..., :3]).sum(axis=(-1, -2)) > 0
    assert not (has_coords & (lm[..., 3].max(axis=-1) == 0)).any()
    assert (skeleton[..., 132:] == 0).all()
    # the scene lets both sensors see every class (scripted walkers, so this tests the world)
    result = evaluate_agents(episodes=6, seed=1, config=WORLD, policies=scripted_policies(WORLD, noise=0.15))
    assert world_bar_failures(result) == [], result
    assert set(result) == set(INTENTS)


def test_a_2_0_release_card_reports_the_world_section_and_its_frames_obey_the_all_zero_rule(tmp_path, monkeypatch):
    import dataclasses
    import functools
    import json

    import pyarrow.parquet as pq

    from generator.recorder import record_episodes
    from generator.release import ReleaseOptions
    from generator.release.build import writer
    from generator.release.versions import preset

    small = dataclasses.replace(preset("mini", 2), config="2.0")
    monkeypatch.setattr(writer, "preset", lambda *args, **kwargs: small)
    recorder = functools.partial(record_episodes, policies=scripted_policies(WORLD, noise=0.15))
    root = writer.build_release("mini", tmp_path, ReleaseOptions(recorder=recorder, workers=1, progress=False))
    card = (root / "DATACARD.md").read_text()
    assert "## World and sensors per class (docs/design.md section 11)" in card
    manifest = json.loads((root / "manifest.json").read_text())
    assert set(manifest["counts"]["world_shares"]) == set(INTENTS)
    assert manifest["config_digest"] == config_digest(WORLD)
    table = pq.read_table(root / "train" / "skeleton.parquet")
    values = np.stack([table.column(f"k{i:03d}").to_numpy() for i in range(132)], axis=1).reshape(-1, 33, 4)
    has_coords = np.abs(values[..., :3]).sum(axis=(1, 2)) > 0
    assert has_coords.any() and not (has_coords & (values[..., 3].max(axis=1) == 0)).any()


@pytest.mark.slow
def test_mini_is_a_small_2_0_built_from_the_2_0_policies(tmp_path):
    import json

    from generator.agents import world_policy_dir
    from generator.policy_io import policy_paths
    from generator.release import ReleaseOptions
    from generator.release.build.writer import build_release
    from schemas.kit.sha256 import sha256_file

    root = build_release("mini", tmp_path, ReleaseOptions(episodes_per_class=1, workers=1, progress=False))
    manifest = json.loads((root / "manifest.json").read_text())
    folder = world_policy_dir("2.0")
    assert manifest["behaviour"]["policies"] == {i: sha256_file(policy_paths(i, folder)["zip"]) for i in INTENTS}
    assert manifest["config_digest"] == config_digest(WORLD)
    assert "World and sensors per class" in (root / "DATACARD.md").read_text()
