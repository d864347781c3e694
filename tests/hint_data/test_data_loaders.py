"""Public loaders: tables, joins, splits, argument checks and damaged files."""

from __future__ import annotations

import pandas as pd
import pytest

import hint_data
from hint_data.audit import audit_release
from hint_data.errors import CorruptFileError, InvalidParameterError, ReleaseNotFoundError, UnknownVersionError
from hint_data.release import SKELETON_COLUMNS, STATE_COLUMNS, open_release
from tests.hint_data.support import install


def test_load_train_lidar_split(mini_installed):
    df = hint_data.load_train("mini", modality="lidar", split="train")
    assert set(df["split"].unique()) == {"train"}
    assert list(STATE_COLUMNS) == [c for c in df.columns if c in STATE_COLUMNS]
    assert isinstance(df["x_H"].dtype, pd.ArrowDtype)
    assert "k000" not in df.columns


def test_splits_partition_the_training_corpus(mini_installed):
    sizes = {s: len(hint_data.load_train("mini", split=s)) for s in ("train", "val", "test")}
    full = pd.read_parquet(mini_installed / "train/lidar.parquet")
    assert sum(sizes.values()) == len(full)
    episodes = [set(hint_data.load_train("mini", split=s)["episode_id"]) for s in ("train", "val", "test")]
    assert not (episodes[0] & episodes[1]) and not (episodes[0] & episodes[2]), "splits are by episode"


def test_load_train_both_joins_on_episode_and_frame(mini_installed):
    both = hint_data.load_train("mini", modality="both", split="val")
    lidar = hint_data.load_train("mini", modality="lidar", split="val")
    skeleton = hint_data.load_train("mini", modality="skeleton", split="val")
    assert len(both) == len(lidar) == len(skeleton)
    assert set(STATE_COLUMNS) <= set(both.columns) and set(SKELETON_COLUMNS) <= set(both.columns)
    assert both.columns.is_unique
    pd.testing.assert_series_equal(both["k010"], skeleton["k010"])
    pd.testing.assert_series_equal(both["x_H"], lidar["x_H"])


def test_both_join_works_when_rows_are_in_different_order(mini_source, tmp_path):
    root = install(mini_source, tmp_path / "copy")
    path = root / "train/skeleton.parquet"
    shuffled = pd.read_parquet(path).sample(frac=1.0, random_state=0)
    shuffled.to_parquet(path, index=False)
    both = hint_data.load_train(root, modality="both", split="train")
    skeleton = pd.read_parquet(path)
    expected = skeleton.set_index(["episode_id", "frame"]).loc[
        list(zip(both["episode_id"], both["frame"], strict=True)), "k005"
    ].to_numpy()
    assert (both["k005"].to_numpy() == expected).all()


def test_test_inputs_have_no_labels_and_differ_by_noise(mini_installed):
    clean = hint_data.load_test_inputs("mini", noise=0.0, modality="both")
    noisy = hint_data.load_test_inputs("mini", noise=0.1, modality="both")
    assert "label" not in clean.columns and "split" not in clean.columns
    assert clean[["episode_id", "frame"]].equals(noisy[["episode_id", "frame"]])
    assert not clean["x_H"].equals(noisy["x_H"])


def test_labels_truth_and_triggers(mini_installed):
    labels = hint_data.load_test_labels("mini")
    assert set(labels.columns) == {"episode_id", "label"} and set(labels["label"]) <= {0, 1, 2}
    truth = hint_data.load_truth("mini")
    assert {"d_HR", "phase"} <= set(truth.columns)
    triggers = hint_data.load_triggers("mini")
    assert set(triggers["trigger_type"]) == {"spatial", "temporal"}
    assert set(triggers["episode_id"]) <= set(labels["episode_id"])


def test_a_folder_path_works_as_the_version(mini_source):
    assert len(hint_data.load_train(mini_source)) > 0
    assert len(hint_data.load_train(str(mini_source))) > 0


NOISE_FIX = " The test inputs are released at these sigmas only."


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: hint_data.load_train("mini", split="tran"),
         "The 'split' parameter of load_train must be one of 'train', 'val', 'test'. Got 'tran' instead. "
         "Did you mean 'train'? The training corpus is split 60/20/20 by episode; the test set is load_test_inputs."),
        (lambda: hint_data.load_train("mini", modality="video"),
         "The 'modality' parameter of load_train must be one of 'lidar', 'skeleton', 'both'. Got 'video' instead. "
         "'both' joins the lidar and skeleton columns."),
        (lambda: hint_data.load_test_inputs("mini", noise=0.3),
         "The 'noise' parameter of load_test_inputs must be one of 0.0, 0.05, 0.1. Got 0.3 instead." + NOISE_FIX),
        (lambda: hint_data.load_test_inputs("mini", noise="0.05"),
         "The 'noise' parameter of load_test_inputs must be one of 0.0, 0.05, 0.1. Got '0.05' instead." + NOISE_FIX),
        (lambda: hint_data.load_test_inputs("mini", modality="Lidar"),
         "The 'modality' parameter of load_test_inputs must be one of 'lidar', 'skeleton', 'both'. "
         "Got 'Lidar' instead. Did you mean 'lidar'? 'both' joins the lidar and skeleton columns."),
        (lambda: hint_data.get("mini", source="web"),
         "The 'source' parameter of get must be one of 'auto', 'download', 'regenerate'. Got 'web' instead. "
         "'auto' downloads when a mirror is registered and regenerates otherwise."),
    ],
    ids=["split", "modality", "noise-level", "noise-type", "test-modality", "source"],
)
def test_each_bad_argument_gets_the_standard_message(mini_installed, call, message):
    with pytest.raises(InvalidParameterError) as err:
        call()
    assert str(err.value) == message
    assert isinstance(err.value, ValueError)


@pytest.mark.parametrize(
    ("call", "error", "start"),
    [
        (lambda: hint_data.get("v 3"), InvalidParameterError,
         "The 'version' parameter of get must be a version id like '1.0' or 'mini'"),
        (lambda: open_release(3), TypeError, "The 'version_or_path' parameter of open_release must be a version "
                                             "string, a folder path or a Release. Got 3 instead."),
        (lambda: audit_release("mini", split="train"), InvalidParameterError,
         "The 'split' parameter of audit_release must be one of 'test', 'val'. Got 'train' instead."),
    ],
    ids=["get-version", "open-release", "audit-split"],
)
def test_other_bad_arguments_name_the_function_before_any_work(call, error, start):
    with pytest.raises(error) as err:
        call()
    assert str(err.value).startswith(start) and str(err.value).endswith(".")


def test_noise_is_matched_to_the_released_level(mini_installed):
    assert len(hint_data.load_test_inputs("mini", noise=0.05000000001)) > 0
    assert len(hint_data.load_test_inputs("mini", noise=0)) > 0


def test_unknown_version_suggests_the_closest(hint_data_home):
    with pytest.raises(UnknownVersionError) as err:
        hint_data.load_train("mnii")
    assert "Did you mean 'mini'?" in str(err.value) and "1.0, 2.0, 3.0, mini" in str(err.value)


def test_registered_version_not_in_cache_says_how_to_get_it(hint_data_home):
    with pytest.raises(ReleaseNotFoundError, match="hint-data get mini"):
        hint_data.load_train("mini")


def test_partial_release_without_manifest_is_not_used(mini_installed):
    (mini_installed / "manifest.json").unlink()
    with pytest.raises(ReleaseNotFoundError, match="incomplete"):
        hint_data.load_train("mini")


def test_corrupt_parquet_is_a_clear_error(mini_installed):
    path = mini_installed / "train/lidar.parquet"
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(CorruptFileError, match="not a readable Parquet file") as err:
        hint_data.load_train("mini")
    assert "hint-data verify" in str(err.value)


def test_missing_table_is_a_clear_error(mini_installed):
    (mini_installed / "test/noise-0.05/skeleton.parquet").unlink()
    with pytest.raises(ReleaseNotFoundError, match="missing"):
        hint_data.load_test_inputs("mini", noise=0.05, modality="skeleton")


def test_public_api_is_lazy_and_every_name_resolves():
    code = (
        "import sys, hint_data\n"
        "assert 'pandas' not in sys.modules and 'torch' not in sys.modules, sorted(sys.modules)\n"
        "missing = [n for n in hint_data.__all__ if getattr(hint_data, n, None) is None]\n"
        "assert not missing, missing\n"
        "assert hint_data.verify.__name__ == 'verify_release'\n"
    )
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_release_of_another_format_version_is_refused_with_both_versions(mini_source, tmp_path):
    import json

    from hint_data.errors import UnsupportedFormatError

    root = install(mini_source, tmp_path / "copy")
    manifest = json.loads((root / "manifest.json").read_text())
    manifest["format_version"] = "2"
    (root / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(UnsupportedFormatError) as err:
        hint_data.load_train(root)
    assert "'2'" in str(err.value) and "'1'" in str(err.value)


def test_an_opened_release_works_as_the_version(mini_source):
    release = hint_data.open_release(mini_source)
    assert hint_data.open_release(release) is release
    assert len(hint_data.load_triggers(release)) == len(hint_data.load_triggers(mini_source))
