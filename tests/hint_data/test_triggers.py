"""The training's trigger snapshots (hint_data.triggers) are cut at the release's own spatial triggers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from hint_data.release import LAYOUT, open_release
from hint_data.synthetic import make_release
from hint_data.triggers import approach_frames, gate_snapshots, trigger_windows
from hint_data.windows import load_split
from hint_eval.models.checks import synthetic_episodes

ALL = tuple(int(r) for r in LAYOUT["triggers"]["spatial"])


def test_a_release_reads_its_spatial_triggers_from_its_registry_entry(tmp_path):
    three = open_release(make_release(tmp_path / "a", version="3.0", train_per_class=5, frames=120))
    other = open_release(make_release(tmp_path / "b", version="fake", train_per_class=5, frames=120))
    assert three.spatial_triggers == (2, 3, 4, 5)  # schemas/versions.json: 3.0 has no 1 m trigger
    assert other.spatial_triggers == ALL  # unregistered: the layout's
    val = load_split(three, "val")
    assert val.spatial_triggers == (2, 3, 4, 5) and val.select(slice(0, 1)).spatial_triggers == (2, 3, 4, 5)
    assert load_split(other, "train").spatial_triggers == ALL


def test_snapshots_outside_the_release_distances_are_left_out():
    eps = synthetic_episodes(2, 150, seed=0)  # collaborative people walk up to the robot: they reach 1 m
    _, every = gate_snapshots(eps)
    assert "spatial-1" in set(every.cell())
    three = replace(eps, spatial_triggers=(2, 3, 4, 5))
    _, kept = gate_snapshots(three)
    dropped = every.cell() == "spatial-1"
    assert "spatial-1" not in set(kept.cell()) and len(kept) == len(every) - dropped.sum()
    assert set(trigger_windows(three)["cell"]) == set(every.cell()[~dropped])
    # the approach phase ends at each episode's last kept trigger, not at a 1 m crossing after it
    late = replace(three, lidar=three.lidar.copy())
    late.lidar[:, :120, 4] = np.maximum(late.lidar[:, :120, 4], 3.5)  # 1 m first crossed at frame 120, after 9 s
    _, late_kept = gate_snapshots(late)
    phase = approach_frames(late)
    for e in range(eps.n_episodes):
        assert phase[e].sum() == late_kept.frame[late_kept.episode == e].max() + 1
    assert phase[:, 119].sum() < approach_frames(replace(late, spatial_triggers=None))[:, 119].sum()


def test_all_distances_or_none_keep_every_snapshot():
    eps = synthetic_episodes(1, 120, seed=1)
    _, base = gate_snapshots(eps)
    _, same = gate_snapshots(replace(eps, spatial_triggers=ALL))
    assert np.array_equal(base.cell(), same.cell()) and np.array_equal(base.frame, same.frame)
