"""The synthetic fixture release follows the layout that the real release writer uses."""

import json

import pandas as pd

import schemas


def test_fake_release_has_every_layout_file(fake_release):
    manifest = json.loads((fake_release / "manifest.json").read_text())
    paths = {f["path"] for f in manifest["files"]}
    for key in ["train_lidar", "train_skeleton", "test_labels", "test_truth", "test_triggers"]:
        assert schemas.layout()["files"][key] in paths
    triggers = pd.read_parquet(fake_release / "test/triggers.parquet")
    assert set(triggers["trigger_type"]) == {"spatial", "temporal"}
    assert len(paths) > 10
