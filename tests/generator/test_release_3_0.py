"""A 3.0 release: its trigger set (no 1 m cell), the commitment frame in the private truth table, a robot
pose per episode; and the 2.0 truth table without the new column."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import schemas
from generator.agents.scripted import ScriptedPolicy
from generator.config import load_world
from generator.policy_io import CONTROLLER
from generator.recorder import record_episodes
from generator.release import ReleaseOptions, build_release
from generator.release.build.scripted import scripted_episodes
from generator.release.versions import preset
from hint_data.release import open_release

LAYOUT = schemas.layout()


@pytest.fixture(scope="module")
def release_3_0(tmp_path_factory):
    """3.0 with two episodes per class, from the physics recorder driven by the scripted controller."""
    recorder = functools.partial(record_episodes, policies={CONTROLLER: ScriptedPolicy(CONTROLLER, load_world("3.0"))})
    return build_release("3.0", tmp_path_factory.mktemp("r3"),
                         ReleaseOptions(episodes_per_class=2, workers=1, recorder=recorder, progress=False))


def test_the_3_0_preset_has_the_counts_of_2_0_and_no_1_m_trigger():
    p, old = preset("3.0"), preset("2.0")
    assert (p.train_per_class, p.test_per_class, p.gate, p.ids) == (old.train_per_class, old.test_per_class, True,
                                                                    "keyed")
    assert p.config == "3.0" and p.seed not in (preset("1.0").seed, old.seed, preset("mini").seed)
    assert p.spatial_triggers == (2, 3, 4, 5) and old.spatial_triggers == tuple(LAYOUT["triggers"]["spatial"])


@pytest.mark.slow
def test_a_3_0_release_has_no_1_m_cell_and_records_the_commitment(release_3_0):
    rel = open_release(release_3_0)
    truth = rel.read_numpy_table("test_truth")
    trig = rel.read_numpy_table("test_triggers")
    spatial = trig[trig["trigger_type"] == "spatial"]
    assert set(spatial["trigger_value"]) <= {2, 3, 4, 5} and len(spatial)
    for eid, rows in truth.groupby("episode_id"):
        d, frame = rows["d_HR"].to_numpy(), rows["frame"].to_numpy()
        reached = {r for r in (2, 3, 4, 5) if (d <= r).any()}
        got = spatial[spatial["episode_id"] == eid]
        assert set(got["trigger_value"]) == reached
        for r, f in zip(got["trigger_value"], got["frame"], strict=True):
            assert f == np.flatnonzero(d <= r)[0]
        commit = rows["commit_frame"].to_numpy()
        assert commit.dtype == np.int32 and (commit == commit[0]).all() and 20 <= commit[0] <= 120
        assert ((rows["phase"].to_numpy() == "route") == (frame < commit[0])).all()  # the route until commitment
    poses = truth.groupby("episode_id")[["x_R", "y_R", "yaw_R"]].first().to_numpy()
    assert len(np.unique(poses, axis=0)) == len(poses)  # a layout per episode
    lidar = rel.read_numpy_table("test_lidar", noise=0.0)
    assert np.abs(lidar["x_R"].to_numpy() - truth["x_R"].to_numpy()).max() < 0.05  # odometry sees the drawn pose
    card = (release_3_0 / "DATACARD.md").read_text()
    assert "Spatial triggers at 1 m are not part of this release" in card and "| spatial 1 m |" not in card
    assert "### One controller, a commitment time, a layout per episode" in card
    assert set(rel.manifest["counts"]["commit_s"]) == {"adversarial", "collaborative", "neutral"}
    assert set(rel.manifest["behaviour"]["policies"]) == {CONTROLLER}


def test_a_2_0_truth_table_keeps_its_columns(tmp_path):
    root = build_release("mini", tmp_path, ReleaseOptions(episodes_per_class=1, workers=1, recorder=scripted_episodes,
                                                          progress=False))
    rel = open_release(root)
    truth = rel.read_numpy_table("test_truth")
    assert [c for c in truth.columns if c not in ("episode_id", "frame", "t")] == LAYOUT["truth_columns"]
    assert "commit_s" not in rel.manifest["counts"] and "One controller" not in (root / "DATACARD.md").read_text()
