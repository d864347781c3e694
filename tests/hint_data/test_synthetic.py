"""hint_data.synthetic.make_release: a release in the layout the real writer uses, that the toolkit reads as one."""

from __future__ import annotations

import json

import pandas as pd
import pytest

import hint_data
import schemas
from hint_data.errors import InvalidParameterError
from hint_data.integrity import verify_release
from hint_data.synthetic import make_release

SMALL = {"train_per_class": 2, "test_per_class": 2, "frames": 40}


def test_fake_release_has_every_layout_file(fake_release):
    manifest = json.loads((fake_release / "manifest.json").read_text())
    paths = {f["path"] for f in manifest["files"]}
    for key in ["train_lidar", "train_skeleton", "test_labels", "test_truth", "test_triggers"]:
        assert schemas.layout()["files"][key] in paths
    triggers = pd.read_parquet(fake_release / "test/triggers.parquet")
    assert set(triggers["trigger_type"]) == {"spatial", "temporal"}
    assert len(paths) > 10


def test_the_release_verifies_and_loads_like_a_real_one(fake_release):
    assert verify_release(fake_release).ok
    train = hint_data.load_train(fake_release, modality="both", split="train")
    assert set(train["label"]) == {0, 1, 2} and "track_valid" in train.columns
    snap = next(hint_data.iter_snapshots(fake_release, noise=0.05, trigger_type="temporal"))
    assert snap["lidar"].shape == (schemas.layout()["window"], 9) and snap["version"] == "fake"


def test_the_same_arguments_write_the_same_files_and_another_seed_others(tmp_path):
    def digests(folder):
        return {f["path"]: f["sha256"] for f in json.loads((folder / "manifest.json").read_text())["files"]}

    a = make_release(tmp_path / "a", "s", **SMALL)
    b = make_release(tmp_path / "b", "s", **SMALL)
    c = make_release(tmp_path / "c", "s", **SMALL, seed=1)
    assert a.name == "hint-s" and digests(a) == digests(b)
    assert digests(a)["train/lidar.parquet"] != digests(c)["train/lidar.parquet"]


@pytest.mark.parametrize(("argument", "value", "words"), [
    ("version", "no spaces", "The 'version' parameter of make_release must be a version id"),
    ("frames", 5, "The 'frames' parameter of make_release must be an integer in [20, 600]. Got 5 instead."),
    ("behaviour", "presense", "Did you mean 'presence'?"),
])
def test_a_bad_argument_is_one_message_and_writes_nothing(tmp_path, argument, value, words):
    with pytest.raises(InvalidParameterError) as err:
        make_release(tmp_path, **{"version": "s", **SMALL, argument: value})
    assert words in str(err.value)
    assert list(tmp_path.iterdir()) == []
