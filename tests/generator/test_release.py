"""Behaviour of the release writer on the ``mini`` preset (scripted kinematic episodes for speed)."""

from __future__ import annotations

import dataclasses
import errno
import hashlib
import json
import pickle
import subprocess
import sys
from pathlib import Path

import jsonschema
import numpy as np
import pyarrow.parquet as pq
import pytest

import schemas
from generator.errors import ReleaseError
from generator.release import ReleaseOptions, build_release
from generator.release.build import writer as writer_mod
from generator.release.build.scripted import scripted_episodes
from generator.release.versions import episode_seed, preset, split_of
from hint_data.release import open_release

LAYOUT = schemas.layout()
FILES = LAYOUT["files"]
NOISES = LAYOUT["noise_levels"]


def build(out: Path, **kw) -> Path:
    kw.setdefault("workers", 2)
    return build_release("mini", out, ReleaseOptions(recorder=scripted_episodes, progress=False, **kw))


@pytest.fixture(scope="module")
def mini(tmp_path_factory) -> Path:
    return build(tmp_path_factory.mktemp("mini-a"))


def all_files(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.slow
def test_regeneration_is_byte_identical_whatever_the_workers(mini, tmp_path):
    again = build(tmp_path, workers=1)
    assert all_files(again) == all_files(mini)


def test_manifest_lists_every_file_with_size_and_sha256(mini):
    manifest = json.loads((mini / "manifest.json").read_text())
    jsonschema.Draft202012Validator(schemas.load("manifest.schema.json")).validate(manifest)
    on_disk = {k: v for k, v in all_files(mini).items() if k != "manifest.json"}
    listed = {f["path"]: f for f in manifest["files"]}
    assert set(listed) == set(on_disk)
    for path, data in on_disk.items():
        assert listed[path]["size"] == len(data)
        assert listed[path]["sha256"] == hashlib.sha256(data).hexdigest()
    assert manifest["version"] == "mini"
    assert manifest["episodes_per_class"] == {"train": 5, "test": 3}
    assert manifest["seeds"]["base"] == preset("mini").seed
    assert not list(mini.parent.glob(".hint-mini.partial-*"))


def test_release_reads_through_hint_data_with_the_contract_dtypes(mini):
    rel = open_release(mini)
    lidar = rel.read_numpy_table("train_lidar")
    assert list(lidar.columns) == ["episode_id", "frame", "t", "split", "label", *LAYOUT["lidar_state_columns"],
                                   "track_valid", "a1", "a2"]
    assert lidar["frame"].dtype == np.int32 and lidar["label"].dtype == np.int8
    assert lidar["x_H"].dtype == np.float32 and lidar["track_valid"].dtype == bool
    assert len(lidar) == 15 * LAYOUT["episode_frames"]
    assert set(lidar.groupby("episode_id")["split"].first().value_counts().to_dict().items()) == {
        ("train", 9), ("val", 3), ("test", 3)}  # 60/20/20 by episode, 3/1/1 per class
    per_class = lidar.groupby(["label", "split"])["episode_id"].nunique()
    assert per_class.loc[(0, "train")] == per_class.loc[(1, "train")] == per_class.loc[(2, "train")] == 3
    skel = rel.read_numpy_table("train_skeleton")
    assert skel.shape[1] == 5 + 135 and skel["k134"].dtype == np.float32
    assert np.all(skel[["k132", "k133", "k134"]].to_numpy() == 0)
    test = rel.read_numpy_table("test_lidar", noise=0.05)
    assert "label" not in test.columns and "split" not in test.columns
    ids = test["episode_id"].to_numpy()
    assert list(ids) == sorted(ids)  # sorted by opaque id, then frame
    assert np.all(np.diff(test["frame"].to_numpy().reshape(9, -1), axis=1) == 1)
    labels = rel.read_numpy_table("test_labels")
    assert not any(name in eid for eid in labels["episode_id"] for name in LAYOUT["labels"])
    meta = pq.read_schema(rel.path("test_skeleton", noise=0.1)).metadata
    assert {k.decode() for k in meta} >= set(LAYOUT["parquet_metadata_keys"])
    assert meta[b"hint.dataset_version"] == b"mini"


def test_triggers_come_from_the_ground_truth(mini):
    rel = open_release(mini)
    truth = rel.read_numpy_table("test_truth")
    trig = rel.read_numpy_table("test_triggers")
    assert trig["trigger_value"].dtype == np.int32 and trig["label"].dtype == np.int8
    for row in trig.itertuples():
        d = truth.loc[truth["episode_id"] == row.episode_id, "d_HR"].to_numpy()
        if row.trigger_type == "spatial":
            assert row.frame == np.flatnonzero(d <= row.trigger_value)[0]
        else:
            assert row.frame == 10 * row.trigger_value
    spatial = trig[trig["trigger_type"] == "spatial"]
    for eid, d in truth.groupby("episode_id")["d_HR"]:
        reached = {r for r in LAYOUT["triggers"]["spatial"] if (d <= r).any()}
        assert set(spatial.loc[spatial["episode_id"] == eid, "trigger_value"]) == reached
    assert len(trig[trig["trigger_type"] == "temporal"]) == 9 * 5


def test_snapshots_hold_the_window_of_the_test_inputs(mini):
    rel = open_release(mini)
    trig = rel.read_numpy_table("test_triggers")
    labels = dict(rel.read_numpy_table("test_labels").itertuples(index=False))
    for noise in NOISES:
        lidar = rel.read_numpy_table("test_lidar", noise=noise)
        skel = rel.read_numpy_table("test_skeleton", noise=noise)
        for row in trig.iloc[::7].itertuples():
            snap = pickle.loads(rel.path("snapshot", noise=noise, trigger_type=row.trigger_type,
                                         snapshot_id=row.snapshot_id).read_bytes())
            assert set(snap) == set(schemas.load("snapshot.schema.json")["properties"])
            assert snap["frame"] == row.frame and snap["noise"] == noise and snap["label"] == labels[row.episode_id]
            assert snap["lidar"].shape == (30, 9) and snap["lidar"].dtype == np.float32
            assert snap["skeleton"].shape == (30, 135) and snap["valid"].dtype == bool
            rows = lidar[(lidar["episode_id"] == row.episode_id) & (lidar["frame"] <= row.frame)].tail(30)
            n = len(rows)
            assert snap["valid"].sum() == n and not snap["valid"][: 30 - n].any()
            assert np.array_equal(snap["lidar"][30 - n:], rows[LAYOUT["lidar_state_columns"]].to_numpy())
            sk = skel[(skel["episode_id"] == row.episode_id) & (skel["frame"] <= row.frame)].tail(30)
            assert np.array_equal(snap["skeleton"][30 - n:], sk.iloc[:, 3:].to_numpy())
            assert np.all(snap["lidar"][: 30 - n] == 0)


def test_noise_levels_share_trajectories_but_not_inputs(mini):
    rel = open_release(mini)
    base = rel.read_numpy_table("test_lidar", noise=0.0)
    noisy = rel.read_numpy_table("test_lidar", noise=0.1)
    assert np.array_equal(base["episode_id"], noisy["episode_id"])
    assert not np.allclose(base["x_R"], noisy["x_R"])
    truth = rel.read_numpy_table("test_truth")
    ok = base["track_valid"].to_numpy()
    err0 = np.hypot(base["x_H"] - truth["x_H"], base["y_H"] - truth["y_H"])[ok]
    ok1 = noisy["track_valid"].to_numpy()
    err1 = np.hypot(noisy["x_H"] - truth["x_H"], noisy["y_H"] - truth["y_H"])[ok1]
    assert np.sqrt(np.mean(err0**2)) < 0.15 < np.sqrt(np.mean(err1**2)) + 0.1
    assert np.sqrt(np.mean(err0**2)) < np.sqrt(np.mean(err1**2))


def test_datacard_reports_counts_from_the_data(mini):
    card = (mini / "DATACARD.md").read_text()
    trig = open_release(mini).read_numpy_table("test_triggers")
    for section in ("Frames per class and split", "Snapshots per trigger and class", "Behaviour statistics",
                    "Sensor quality", "Skeleton visibility", "Modelling choices and deviations", "hold-out"):
        assert section in card
    assert "Known flaws" not in card  # 1.0's flaws, fixed in the 2.0 world mini is built in
    n_s1 = int(((trig["trigger_type"] == "spatial") & (trig["trigger_value"] == 1)).sum())
    line = next(x for x in card.splitlines() if x.startswith("| spatial 1 m"))
    assert line.rstrip(" |").endswith(str(n_s1))
    if n_s1 < 9:
        assert "never came within 1 m" in card
    assert "| adversarial | 1800 | 600 | 600 | 1800 |" in card  # 3/1/1 training episodes, 3 test, 600 frames each


def test_an_identical_release_is_left_alone(mini):
    before = (mini / "manifest.json").stat().st_mtime_ns
    assert build(mini.parent) == mini
    assert (mini / "manifest.json").stat().st_mtime_ns == before


def test_a_different_release_in_the_folder_is_refused(mini):
    with pytest.raises(ReleaseError, match=r"already holds a different release.*seeds"):
        build(mini.parent, seed=99)


def test_unknown_version_is_refused_with_the_known_ones(tmp_path):
    with pytest.raises(ReleaseError, match=r"unknown dataset version '1\.1'.*Did you mean '1\.0'.*mini"):
        build_release("1.1", tmp_path)
    assert not list(tmp_path.iterdir())


def test_a_folder_without_manifest_is_refused(tmp_path):
    (tmp_path / "hint-mini").mkdir()
    (tmp_path / "hint-mini" / "notes.txt").write_text("mine")
    with pytest.raises(ReleaseError, match="not a complete release"):
        build(tmp_path)
    assert (tmp_path / "hint-mini" / "notes.txt").exists()


def interrupting(labels, seeds, **kw):
    if seeds[0] >= episode_seed(preset("mini").seed, "test", 0, 0):
        raise KeyboardInterrupt
    return scripted_episodes(labels, seeds, **kw)


def test_ctrl_c_leaves_no_release_behind(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        build_release("mini", tmp_path, ReleaseOptions(recorder=interrupting, workers=1, progress=False))
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_is_reported_and_cleaned_up(tmp_path, monkeypatch):
    def full(self, relative, data, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(self.root / relative))

    monkeypatch.setattr(writer_mod.FileLog, "write_bytes", full)
    with pytest.raises(ReleaseError, match="disk is full"):
        build(tmp_path, workers=1)
    assert list(tmp_path.iterdir()) == []


def test_split_is_60_20_20_by_episode():
    assert [split_of(k, 100) for k in (0, 59, 60, 79, 80, 99)] == ["train", "train", "val", "val", "test", "test"]
    assert [split_of(k, 5) for k in range(5)] == ["train", "train", "train", "val", "test"]
    train = {episode_seed(1, "train", lab, k) for lab in range(3) for k in range(100)}
    test = {episode_seed(1, "test", lab, k) for lab in range(3) for k in range(100)}
    assert len(train) == len(test) == 300 and not train & test


def test_cli_errors_exit_1_without_traceback(tmp_path):
    hint_gen = Path(sys.executable).with_name("hint-gen")
    done = subprocess.run([str(hint_gen), "dataset", "--version", "nope", "--out", str(tmp_path)],
                          capture_output=True, text=True)
    assert done.returncode == 1
    assert "unknown dataset version 'nope'" in done.stderr and "Traceback" not in done.stderr
    usage = subprocess.run([str(hint_gen), "dataset", "--version", "mini", "--out", str(tmp_path), "--workers", "0"],
                           capture_output=True, text=True)
    assert usage.returncode == 2


def test_render_draws_a_release_episode(mini, tmp_path):
    from click.testing import CliRunner
    from PIL import Image

    from generator.cli import cli

    out = tmp_path / "episode.png"
    result = CliRunner().invoke(cli, ["render", "--release", str(mini), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert Image.open(out).size[0] > 800
    bad = CliRunner().invoke(cli, ["render", "not-an-id", "--release", str(mini), "--out", str(out)])
    assert bad.exit_code == 1 and "The 'episode_id' parameter of render_release_episode must be a test episode of " \
        "hint-mini. Got 'not-an-id' instead." in bad.output


@pytest.mark.slow
def test_release_from_the_physics_recorder(tmp_path):
    """The writer on the real recorder (pymunk world), driven by the scripted stand-in policies."""
    import functools

    from generator.agents.scripted import scripted_policies
    from generator.config import load_config
    from generator.recorder import record_episodes

    recorder = functools.partial(record_episodes, policies=scripted_policies(load_config()))
    root = build_release("mini", tmp_path, ReleaseOptions(episodes_per_class=1, workers=1, recorder=recorder,
                                                          progress=False))
    rel = open_release(root)
    truth = rel.read_numpy_table("test_truth")
    lidar = rel.read_numpy_table("test_lidar", noise=0.0)
    ok = lidar["track_valid"].to_numpy()
    err = np.hypot(lidar["x_H"] - truth["x_H"], lidar["y_H"] - truth["y_H"]).to_numpy()[ok]
    assert ok.mean() > 0.5 and np.sqrt(np.mean(err**2)) < 0.15
    assert set(truth["phase"]) <= {"approach", "engaged", "deliver", "explore", "failed"}


def test_cli_writes_a_release_and_prints_its_folder(tmp_path, monkeypatch):
    from click.testing import CliRunner

    from generator.cli import cli

    build = writer_mod.build_release  # the command builds its own options: put the scripted recorder into them
    monkeypatch.setattr(writer_mod, "build_release", lambda version, out, options: build(
        version, out, dataclasses.replace(options, recorder=scripted_episodes)))
    result = CliRunner().invoke(cli, ["dataset", "--version", "mini", "--out", str(tmp_path), "--episodes-per-class",
                                      "1", "--workers", "1"])
    assert result.exit_code == 0, result.output
    assert result.stdout.strip() == str(tmp_path / "hint-mini")
    assert "\r" not in result.stderr  # off a terminal the progress bar stays quiet (no carriage-return flood)
    assert open_release(tmp_path / "hint-mini").manifest["episodes_per_class"] == {"train": 1, "test": 1}


@pytest.mark.slow
def test_release_from_the_shipped_policies(tmp_path):
    """The default path: the recorder with the shipped SAC policies, loaded once before the workers fork.

    On 1.0's world (one episode per class): mini is a small 2.0, whose policies world trains last.
    """
    import torch

    threads = torch.get_num_threads()
    root = build_release("1.0", tmp_path, ReleaseOptions(episodes_per_class=1, workers=2, progress=False))
    assert torch.get_num_threads() == threads
    manifest = open_release(root).manifest
    assert manifest["behaviour"]["recorder"] == "generator.recorder.record_episodes"
    assert set(manifest["behaviour"]["policies"]) == set(LAYOUT["labels"])
    card = (root / "DATACARD.md").read_text()
    assert "not made by the shipped SAC policies" not in card
    flaws = card[card.index("## Known flaws of this release"):card.index("## Frames per class")]  # 1.0 states them
    assert "Adversaries hug the walls" in flaws and "Test labels leak through the ids" in flaws
    assert "| adversarial | " in flaws and "2.0's world bars (docs/design.md section 11): missed:" in flaws


def test_a_small_1_0_build_quotes_the_registered_releases_figures(tmp_path, monkeypatch):
    from generator.release.card.datacard import Card
    from generator.release.card.flaws import flaws_section

    inputs: dict = {}
    render = writer_mod.render_datacard
    monkeypatch.setattr(writer_mod, "render_datacard", lambda card_inputs: (inputs.update(card_inputs),
                                                                            render(card_inputs))[1])
    root = build_release("1.0", tmp_path, ReleaseOptions(episodes_per_class=1, recorder=scripted_episodes,
                                                         progress=False, workers=1))
    card = (root / "DATACARD.md").read_text()
    flaws = card[card.index("## Known flaws of this release"):card.index("## Frames per class")]
    # the 301 frames and the probe figures were measured on the registered release, not on this build
    assert "**301 frames of" not in flaws and "(301 in the registered 1.0 release: 179 in split train" in flaws
    assert "not on this build (1 training and 1 test episodes per class, seed 1)" in flaws
    assert "46.7 % at the reference condition and 69.0 % at the 9 s trigger on the registered 1.0 release" in flaws
    # the registered build (its size and seed) states them as its own, in the words its card has always had
    own = "\n".join(flaws_section(Card({**inputs, "preset": preset("1.0")})))
    assert ("- **301 frames of `train/skeleton.parquet` carry landmark coordinates while every visibility is 0** "
            "(179 in split train, 84 in val, 38 in the hold-out): a side-on person") in own
    assert "Presence alone scores 46.7 % at the reference condition and 69.0 % at the 9 s trigger; the" in own
    assert own.count("registered 1.0 release") == 1 and "not on this build" not in own
