"""The 3.0 world: one controller for every class, a commitment time, a layout drawn per episode,
per-person glance rates; and that nothing of it reaches the 1.0 and 2.0 worlds."""

from __future__ import annotations

import numpy as np
import pytest

from generator import planner
from generator.agents.scripted import ScriptedPolicy
from generator.batch import OBS_SCALE, LabBatch
from generator.config import config_digest, load_config, load_world
from generator.episodes import INTENTS, PHASES
from generator.errors import ConfigError
from generator.layout import draw_layout, layout_rngs
from generator.policy_io import CONTROLLER, policy_names
from generator.recorder import record_episodes, simulate
from generator.world import LabWorld

WORLD = load_world("3.0")
DIGESTS = {"default": "6a0f98ed3a99572495a053d34695d42732823e4516185123fc7758cc8bf99795",
           "2.0": "bacdea390255e8bd37d8c24edf8c472238725a5dc6efda45faadff60148af8be"}  # releases 1.0 and 2.0
ADV, COL, NEU = (INTENTS.index(n) for n in ("adversarial", "collaborative", "neutral"))


def walker() -> dict[str, ScriptedPolicy]:
    return {CONTROLLER: ScriptedPolicy(CONTROLLER, WORLD)}


@pytest.fixture(scope="module")
def same_seeds():
    """12 seeds recorded once per class (36 episodes), with the scripted controller."""
    seeds = np.arange(12) + 4242
    labels = np.repeat([ADV, COL, NEU], len(seeds))
    batch, stats = simulate(labels, np.tile(seeds, 3), WORLD, walker())
    return batch, stats, len(seeds)


def test_the_3_0_world_loads_and_leaves_1_0_and_2_0_as_they_were():
    assert WORLD["behaviours"]["controller"] == "shared" and WORLD["behaviours"]["commit"]["mode"] == "time"
    assert policy_names(WORLD) == (CONTROLLER,) and policy_names(load_world("2.0")) == INTENTS
    for world, digest in DIGESTS.items():
        assert config_digest(load_world(world)) == digest
    assert config_digest(WORLD) not in DIGESTS.values()


def test_the_new_keys_are_validated():
    with pytest.raises(ConfigError, match=r"behaviours\.controller must be one of per_intent, shared"):
        load_config(overrides={"behaviours": {"controller": "shraed"}})
    with pytest.raises(ConfigError, match=r"needs behaviours\.controller: shared"):
        load_config(overrides={"behaviours": {"commit": {"mode": "time"}}})
    with pytest.raises(ConfigError, match=r"'robot\.x_jitter' must be in"):
        load_config(overrides={"robot": {"x_jitter": 3.0}})
    with pytest.raises(ConfigError, match=r"commit\.time_min / _max"):
        load_world("3.0", overrides={"behaviours": {"commit": {"time_min_s": 9.0, "time_max_s": 3.0}}})


def test_every_class_moves_the_same_way_until_it_commits(same_seeds):
    """The same seed under three labels: bit-identical bodies, commands and targets before the commit frame."""
    batch, _, n = same_seeds
    adv, col, neu = (slice(k * n, (k + 1) * n) for k in range(3))
    np.testing.assert_array_equal(batch.commit_frame[adv], batch.commit_frame[col])
    np.testing.assert_array_equal(batch.commit_frame[adv], batch.commit_frame[neu])
    np.testing.assert_array_equal(batch.robot_pose[adv], batch.robot_pose[neu])  # the layout is the class's too
    for i in range(n):
        c = int(batch.commit_frame[i])
        assert 20 <= c <= 120  # 2-12 s
        for name in ("human_xy", "human_yaw", "human_speed", "actions", "target_xy", "phase"):
            field = getattr(batch, name)
            for other in (col, neu):
                np.testing.assert_array_equal(field[i, :c], field[other][i, :c], err_msg=name)
        assert (batch.phase[i, :c] == PHASES.index("route")).all()
        # and from the commit frame on, the target is the class goal
        assert not np.array_equal(batch.target_xy[i, c], batch.target_xy[col][i, c])


def test_after_commitment_each_class_walks_to_its_own_goal(same_seeds):
    batch, stats, _ = same_seeds
    d = batch.distance_to_robot()
    for label, phases in ((ADV, {"deliver", "failed"}), (COL, {"approach", "engaged"}), (NEU, {"explore"})):
        m = batch.labels == label
        after = [PHASES[p] for i in np.flatnonzero(m) for p in batch.phase[i, batch.commit_frame[i]:]]
        assert set(after) <= phases
    assert (stats["deliveries"][batch.labels == ADV] >= 1).all()
    assert (stats["min_robot_distance"][batch.labels == ADV] >= 1.0).all()  # the adversary's clearance
    assert (d[batch.labels == COL].min(axis=1) < 1.2).all()  # collaborators engage
    assert (stats["goals"][batch.labels == NEU] >= 3).all()
    assert not stats["out_of_bounds"].any()


def test_the_observation_never_holds_the_class():
    """13 entries; the 13th is the keep-out radius: the adversary's for everyone before commitment."""
    batch = LabBatch(WORLD, 3)
    obs = batch.reset(np.array([ADV, COL, NEU], np.int8), np.array([7, 7, 7]))
    assert obs.shape == (3, 13)
    np.testing.assert_array_equal(obs[0], obs[1])
    np.testing.assert_array_equal(obs[0], obs[2])
    adv = WORLD["behaviours"]["adversarial"]
    assert obs[0, 12] == pytest.approx((adv["clearance"] + adv["margin"]) * OBS_SCALE)
    planner.commit(batch.state, np.arange(3), batch.xy, 1, WORLD)
    after = batch.observe()[:, 12] / OBS_SCALE
    np.testing.assert_allclose(after, planner.class_keep_out(WORLD), atol=1e-6)
    assert LabBatch(load_world("2.0"), 1).obs_dim == 12


def test_commitment_times_and_glance_rates_follow_their_distributions():
    rngs = layout_rngs(np.arange(3000) + 10)
    steps = np.array([planner.draw_commit_step(r, WORLD) for r in rngs]) / WORLD["rates"]["control_hz"]
    commit = WORLD["behaviours"]["commit"]
    assert np.median(steps) == pytest.approx(commit["time_median_s"], abs=0.2)
    assert steps.min() >= commit["time_min_s"] and steps.max() <= commit["time_max_s"]
    for label, name in enumerate(INTENTS):
        rates = np.array([planner.draw_glance_rate(r, label, WORLD) for r in rngs])
        mean = WORLD["behaviours"][name]["glance_rate_mean"]
        assert rates.mean() == pytest.approx(mean, rel=0.06)
        shape = WORLD["behaviours"]["gaze"]["shape"]
        assert rates.var() == pytest.approx(mean**2 / shape, rel=0.2)  # Gamma(k, mean / k)


def test_glance_rates_reach_the_batch_and_scale_with_the_class(same_seeds):
    batch, _, n = same_seeds
    means = np.array([WORLD["behaviours"][name]["glance_rate_mean"] for name in INTENTS])
    rates = batch.glance_rate_per_s.reshape(3, n)
    np.testing.assert_allclose(rates / means[:, None], np.broadcast_to(rates[0] / means[0], (3, n)), rtol=1e-12)
    old = record_episodes(np.array([0, 1]), np.array([3, 4]), load_world("2.0"),
                          {i: ScriptedPolicy(i, load_world("2.0")) for i in INTENTS})
    assert (old.glance_rate_per_s == 0).all() and old.robot_pose.shape == (2, 3)


def test_the_layout_is_drawn_per_episode_within_its_ranges():
    layout = draw_layout(WORLD, layout_rngs(np.arange(500)))
    robot = WORLD["robot"]
    shift = layout.robot_pose - np.array([robot["x"], robot["y"], robot["yaw"]])
    for k, key in enumerate(("x_jitter", "y_jitter", "yaw_jitter")):
        assert np.abs(shift[:, k]).max() <= robot[key] and shift[:, k].std() > robot[key] / 3
    margin = WORLD["behaviours"]["adversarial"]["dropoff_wall_margin"]
    tables = layout.dropoffs
    assert (tables[..., 0] >= margin).all() and (tables[..., 0] <= WORLD["world"]["lab_width"] - margin).all()
    gap = np.linalg.norm(tables - layout.robot_xy[:, None], axis=-1)
    clearance = WORLD["behaviours"]["adversarial"]["clearance"]
    assert gap.min() > clearance + WORLD["behaviours"]["adversarial"]["arrival_radius"]  # reachable without a breach
    ahead = layout.approach - layout.robot_xy
    heading = np.stack([np.cos(layout.robot_pose[:, 2]), np.sin(layout.robot_pose[:, 2])], -1)
    assert ((ahead * heading).sum(-1) > 0.6).all()  # in front of the robot


def test_each_person_meets_only_its_own_robot():
    world = LabWorld(WORLD, 2)
    world.place_robots(np.array([[3.0, 2.0], [3.0, 5.0]]))
    world.place(np.arange(2), np.array([[3.0, 3.5], [3.0, 3.5]]), np.array([-np.pi / 2, -np.pi / 2]))
    for _ in range(30):
        xy = world.step(np.array([1.0, 1.0]), np.zeros(2))
    assert xy[0, 1] == pytest.approx(2.0 + 0.55, abs=0.05)  # stopped by its own robot's disc (contact slop)
    assert xy[1, 1] < 1.0  # walked on, through where the other episode's robot stands


def test_an_episode_is_the_same_alone_or_in_a_batch():
    labels, seeds = np.array([ADV, COL, NEU, NEU]), np.array([5, 6, 7, 8])
    batch = record_episodes(labels, seeds, WORLD, walker())
    alone = record_episodes(labels[2:3], seeds[2:3], WORLD, walker())
    np.testing.assert_array_equal(batch.human_xy[2], alone.human_xy[0])
    np.testing.assert_array_equal(batch.robot_pose[2], alone.robot_pose[0])
    assert batch.commit_frame[2] == alone.commit_frame[0]


def test_2_0_records_the_frame_it_leaves_the_shared_route():
    world = load_world("2.0")
    policies = {i: ScriptedPolicy(i, world) for i in INTENTS}
    batch = record_episodes(np.array([ADV, COL, NEU]), np.array([21, 22, 23]), world, policies)
    for i in range(3):
        c = int(batch.commit_frame[i])
        assert c > 0
        assert not np.array_equal(batch.target_xy[i, c - 1], batch.target_xy[i, c])  # the route's last via passed
    one = record_episodes(np.array([ADV]), np.array([21]), load_config(),
                          {i: ScriptedPolicy(i, load_config()) for i in INTENTS})
    assert one.commit_frame[0] == 0  # 1.0 has no shared route


def test_the_controller_training_env_draws_every_kind_of_leg():
    """LabEnv(None, mode="train") of a shared world: gymnasium's checker passes; each leg sets its class goal."""
    from gymnasium.utils.env_checker import check_env

    from generator.env import LabEnv
    from generator.errors import GeneratorError

    env = LabEnv(None, config=WORLD, mode="train", duration_s=30.0)
    check_env(env, skip_render_check=True)
    seen = set()
    for seed in range(60):
        env.reset(seed=seed)
        state = env.batch.state
        seen.add(PHASES[int(state.phase[0])])
        radius = env.batch.observe()[0, 12] / OBS_SCALE
        committed = planner.class_keep_out(WORLD)[state.labels[0]]
        expected = committed if state.committed[0] else planner.route_keep_out(WORLD)
        assert radius == pytest.approx(expected, abs=1e-6)
    assert seen == {"route", "approach", "deliver", "explore"}
    with pytest.raises(GeneratorError, match="needs an intent"):
        LabEnv(None, config=WORLD)  # record mode walks one class's episode
