"""hint/Lab-v0: gymnasium conformance, seeding, rewards and terminations, re-targeting, recorder."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import generator  # registers hint/Lab-v0
from generator import behaviours as bh
from generator.agents.scripted import ScriptedPolicy, scripted_policies
from generator.batch import LabBatch
from generator.config import load_config
from generator.episodes import INTENTS, PHASES
from generator.errors import GeneratorError
from generator.recorder import record_episodes, simulate

CONFIG = load_config()


@pytest.mark.parametrize("intent", INTENTS)
def test_env_passes_the_gymnasium_checker(intent):
    env = gym.make("hint/Lab-v0", intent=intent)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space.shape == (12,)
    assert env.action_space.shape == (2,)


def test_unknown_intent_suggests_the_right_one():
    with pytest.raises(GeneratorError, match="Did you mean 'adversarial'"):
        gym.make("hint/Lab-v0", intent="adversary")


def _rollout(env, seed, steps=120):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    out = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        out.append(np.append(obs, reward))
        if terminated or truncated:
            break
    return out


def test_same_seed_same_trajectory_bit_for_bit():
    a = _rollout(gym.make("hint/Lab-v0", intent="neutral"), 5)
    b = _rollout(gym.make("hint/Lab-v0", intent="neutral"), 5)
    c = _rollout(gym.make("hint/Lab-v0", intent="neutral"), 6)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0], c[0])


def test_spawn_region_and_distance():
    batch = LabBatch(CONFIG, 200)
    batch.reset(np.zeros(200, dtype=np.int8), np.arange(200))
    assert (batch.xy[:, 0] >= 0.8).all() and (batch.xy[:, 0] <= 5.2).all()
    assert (batch.xy[:, 1] >= 8.0).all() and (batch.xy[:, 1] <= 9.5).all()
    assert (np.linalg.norm(batch.xy - [3.0, 2.0], axis=1) > 5.5).all()


def test_progress_reward_and_turn_cost():
    env = generator.env.LabEnv("collaborative")
    env.reset(seed=1)
    env.batch.place(0, [3.0, 6.0], -np.pi / 2)  # facing the approach point (3.0, 2.8)
    rewards = [env.step(np.array([1.0, 0.0], dtype=np.float32))[1] for _ in range(5)]
    assert all(r > 0 for r in rewards[1:])  # walking toward the target earns 5 * progress
    env.batch.place(0, [3.0, 6.0], -np.pi / 2)
    _, r_turn, *_ = env.step(np.array([-1.0, 1.0], dtype=np.float32))
    assert r_turn < 0  # standing still and turning only costs


def test_adversarial_clearance_breach_fails_and_terminates_in_training():
    env = generator.env.LabEnv("adversarial", mode="train")
    env.reset(seed=2)
    env.batch.place(0, [3.0, 3.1], -np.pi / 2)  # 1.1 m in front of the robot, walking at it
    seen = []
    for _ in range(20):
        _, reward, terminated, _, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        seen.append(reward)
        if terminated:
            break
    assert terminated and info["failed"] and min(seen) < -90


def test_breach_is_recorded_not_cut_short_in_record_mode():
    env = generator.env.LabEnv("adversarial")
    env.reset(seed=2)
    env.batch.place(0, [3.0, 3.1], -np.pi / 2)
    phases = []
    for _ in range(20):
        _, _, terminated, truncated, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        assert not terminated and not truncated
        phases.append(info["phase"])
    assert "failed" in phases and env.batch.state.failures[0] == 1  # penalized once per leg


def test_leaving_the_lab_is_penalized_and_terminal():
    env = generator.env.LabEnv("neutral")
    env.reset(seed=3)
    env.batch.place(0, [7.5, 5.0], 0.0)  # beyond the right wall
    _, reward, terminated, _, _ = env.step(np.array([0.0, 0.0], dtype=np.float32))
    assert terminated and reward < -90 and env.batch.state.out_of_bounds[0]


def test_goals_are_retargeted():
    batch = LabBatch(CONFIG, 3)
    batch.reset(np.array([0, 1, 2], dtype=np.int8), np.array([1, 2, 3]))
    drops = bh.dropoffs(CONFIG)
    first_drop = batch.state.dropoff_index[0]
    waypoint = batch.state.target[2].copy()
    batch.place(np.arange(3), np.stack([drops[first_drop], bh.approach_point(CONFIG), waypoint]),
                np.array([0.0, 0.0, 0.0]))
    result = batch.step(np.array([[-1.0, 0.0]] * 3))
    assert result.outcome.goal.all() and (result.reward > 90).all()
    assert np.array_equal(batch.state.target[0], drops[(first_drop + 1) % len(drops)])  # alternates
    assert batch.state.deliveries[0] == 1
    assert PHASES[batch.state.phase[1]] == "engaged"
    assert not np.array_equal(batch.state.target[2], waypoint) and batch.state.goals[2] == 1
    assert not result.terminated.any()  # record mode continues after goals


def test_engaged_collaborator_holds_and_faces_the_robot():
    batch = LabBatch(CONFIG, 1)
    batch.reset(np.array([1], dtype=np.int8), np.array([4]))
    batch.place(0, bh.approach_point(CONFIG), 0.0)  # arrived, facing +x (robot is at -y)
    for _ in range(30):
        result = batch.step(np.array([[1.0, 1.0]]))  # the policy's wish is overridden while engaged
    assert PHASES[batch.state.phase[0]] == "engaged"
    assert batch.v[0] == 0.0 and result.actions[0, 0] == -1.0
    assert abs(np.arctan2(np.sin(batch.yaw[0] + np.pi / 2), np.cos(batch.yaw[0] + np.pi / 2))) < 0.1


def test_batched_stepping_equals_the_single_env():
    labels, seeds = np.array([2, 0, 1], dtype=np.int8), np.array([7, 8, 9])
    batch = LabBatch(CONFIG, 3)
    obs_b = batch.reset(labels, seeds)
    env = generator.env.LabEnv("adversarial")
    obs_e, _ = env.reset(seed=8)
    assert np.array_equal(obs_b[1], obs_e)
    policy = ScriptedPolicy("adversarial", CONFIG)
    for _ in range(100):
        actions = np.zeros((3, 2), dtype=np.float32)
        actions[1] = policy.predict(obs_b[1])[0]
        obs_b = batch.step(actions).obs
        obs_e, *_ = env.step(policy.predict(obs_e)[0])
        assert np.array_equal(obs_b[1], obs_e)


def test_recorder_fills_every_field_deterministically():
    labels, seeds = np.array([0, 1, 2, 2]), np.array([10, 11, 12, 13])
    policies = scripted_policies(CONFIG)
    a = record_episodes(labels, seeds, CONFIG, policies=policies)
    b = record_episodes(labels, seeds, CONFIG, policies=policies)
    t = round(CONFIG["episode"]["duration_s"] * CONFIG["rates"]["control_hz"])
    assert a.human_xy.shape == (4, t, 2) and a.actions.shape == (4, t, 2) and a.phase.shape == (4, t)
    assert a.actions.dtype == np.float32 and a.phase.dtype == np.int8 and a.labels.dtype == np.int8
    for name in ("human_xy", "human_yaw", "human_speed", "human_omega", "actions", "target_xy", "phase"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert (a.human_speed >= 0).all() and (a.human_speed <= 1.4 + 1e-9).all()
    assert np.abs(a.actions).max() <= 1.0
    assert set(np.unique(a.phase[0])) <= {PHASES.index("deliver"), PHASES.index("failed")}
    assert PHASES.index("engaged") in a.phase[1]
    sub = record_episodes(labels[2:3], seeds[2:3], CONFIG, policies=policies)
    assert np.array_equal(sub.human_xy[0], a.human_xy[2])  # an episode does not depend on its batch


def test_recorder_refuses_bad_arguments():
    with pytest.raises(GeneratorError) as err:
        record_episodes(np.array([3]), np.array([0]), CONFIG, policies=scripted_policies(CONFIG))
    text = str(err.value)  # the name, the rule, the value and the fix
    assert text.startswith("The 'labels' parameter of record_episodes must be intent labels in 0..2. Got [3] instead.")
    assert text.endswith("Every label is an intent's index: 0 adversarial, 1 collaborative, 2 neutral.")
    with pytest.raises(GeneratorError, match="no policy given for intent"):
        record_episodes(np.array([0]), np.array([0]), CONFIG, policies={"neutral": None})


def test_scripted_adversary_walks_around_the_keep_out_disc():
    batch, stats = simulate(np.zeros(10, dtype=int), np.arange(10), CONFIG, policies=scripted_policies(CONFIG))
    assert (stats["deliveries"] >= 1).all()
    assert (stats["min_robot_distance"] >= CONFIG["behaviours"]["adversarial"]["clearance"]).all()
    assert batch.n_frames == 600


def test_adversarial_margin_shaping_penalizes_skimming_the_clearance_disc():
    def reward_at(x, label):
        batch = LabBatch(CONFIG, 1)
        batch.reset(np.array([label], dtype=np.int8), np.array([0]))
        batch.place(0, [3.0 + x, 2.0], 0.0)  # standing still: no progress, no turning
        return batch.step(np.array([[-1.0, 0.0]])).reward[0]

    assert reward_at(1.1, bh.ADV) < -0.5          # 1.1 m from the robot: inside the 0.5 m band
    assert reward_at(2.5, bh.ADV) == 0.0           # outside the band: nothing
    assert reward_at(1.1, bh.NEU) == 0.0           # only adversaries are shaped


def test_importing_the_package_registers_the_env_id():
    """``import generator`` alone is enough for gymnasium.make (the id is registered lazily)."""
    import subprocess
    import sys

    code = (
        "import gymnasium, generator; env = gymnasium.make('hint/Lab-v0', intent='neutral'); "
        "print(env.reset(seed=0)[0].shape)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(12,)"


def test_batch_mode_and_scripted_intent_are_checked_with_the_house_message():
    from generator.agents.scripted import ScriptedPolicy
    from generator.batch import LabBatch

    with pytest.raises(GeneratorError, match=r"^The 'mode' parameter of LabBatch must be one of 'record', 'train'\. "
                                             r"Got 'play' instead\. Use 'record'"):
        LabBatch(CONFIG, 1, mode="play")
    with pytest.raises(ValueError, match=r"^The 'intent' parameter of ScriptedPolicy must be one of 'adversarial', "
                                         r"'collaborative', 'neutral'\. Got 'friendly' instead\."):
        ScriptedPolicy("friendly", CONFIG)
