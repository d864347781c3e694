"""Load the tables of a release as pyarrow-backed pandas DataFrames.

``version`` is a registered version in the data root (``"mini"``, ``"1.0"``) or the path of a
release folder. Every function reads through :func:`hint_data.release.open_release`.

Example::

    import hint_data
    train = hint_data.load_train("mini", modality="both", split="train")
    inputs = hint_data.load_test_inputs("mini", noise=0.05, modality="lidar")
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pyarrow as pa

from hint_data.errors import CorruptFileError, LabelsHiddenError
from hint_data.params import MODALITY, SPLIT, check, check_noise
from hint_data.release import SKELETON_COLUMNS, Release, open_release

KEYS: tuple[str, ...] = ("episode_id", "frame")


def _join(lidar: pa.Table, skeleton: pa.Table, where: str) -> pd.DataFrame:
    """Join the LiDAR and skeleton tables on (episode_id, frame); the skeleton adds only k000..k134."""
    if lidar.num_rows != skeleton.num_rows:
        raise CorruptFileError(
            f"{where}: the LiDAR table has {lidar.num_rows} rows but the skeleton table {skeleton.num_rows}; they "
            f"must hold the same frames. Run 'hint-data verify' on the release and 'hint-data get' to replace it."
        )
    have = set(lidar.column_names)
    extra = [c for c in skeleton.column_names if c not in have]
    if all(lidar.column(k).equals(skeleton.column(k)) for k in KEYS):
        # the writer emits both tables in the same row order: appending columns is exact and cheap
        joined = pa.Table.from_arrays(
            [*lidar.columns, *(skeleton.column(c) for c in extra)], names=[*lidar.column_names, *extra]
        ).replace_schema_metadata(lidar.schema.metadata)
        return joined.to_pandas(types_mapper=pd.ArrowDtype)
    left = lidar.to_pandas(types_mapper=pd.ArrowDtype)
    right = skeleton.select([*KEYS, *extra]).to_pandas(types_mapper=pd.ArrowDtype)
    joined = left.merge(right, on=list(KEYS), how="inner", validate="one_to_one")
    if len(joined) != len(left):
        raise CorruptFileError(
            f"{where}: the LiDAR and skeleton tables do not hold the same (episode_id, frame) pairs. "
            f"Run 'hint-data verify' on the release and 'hint-data get' to replace it."
        )
    return joined


def _modality_tables(release: Release, modality: str, lidar_key: str, skeleton_key: str, **kw) -> pd.DataFrame:
    if modality == "lidar":
        return release.read_table(lidar_key, **kw)
    if modality == "skeleton":
        return release.read_table(skeleton_key, **kw)
    lidar = release.read_arrow(lidar_key, **kw)
    skeleton = release.read_arrow(skeleton_key, columns=[*KEYS, *SKELETON_COLUMNS], **kw)
    return _join(lidar, skeleton, str(release.root))


def load_train(version: str | Path, modality: str = "lidar", split: str = "train") -> pd.DataFrame:
    """The training-corpus rows of one split (60/20/20 by episode) as a pyarrow-backed DataFrame.

    ``modality="lidar"`` gives episode_id, frame, t, split, label, the 9 state columns,
    track_valid, a1, a2; ``"skeleton"`` gives k000..k134 instead of the state; ``"both"`` joins the
    two on (episode_id, frame).
    """
    check(MODALITY, modality, "load_train")
    check(SPLIT, split, "load_train")
    release = open_release(version)
    return _modality_tables(
        release, modality, "train_lidar", "train_skeleton", filters=[("split", "==", split)]
    ).reset_index(drop=True)


def load_test_inputs(version: str | Path, noise: float = 0.0, modality: str = "lidar") -> pd.DataFrame:
    """The model inputs of every test episode at noise level ``noise`` (no label columns)."""
    check(MODALITY, modality, "load_test_inputs")
    level = check_noise(noise, "load_test_inputs")
    return _modality_tables(open_release(version), modality, "test_lidar", "test_skeleton", noise=level)


def _hidden_guard(release: Release, what: str) -> None:
    if release.public:
        raise LabelsHiddenError(
            f"release {release.root} is a public export: {what} is left out so that a leaderboard can keep the "
            f"test labels hidden. Use the full release ('hint-data get {release.version}') to read it."
        )


def load_test_labels(version: str | Path) -> pd.DataFrame:
    """The label (0 adversarial, 1 collaborative, 2 neutral) of every test episode: episode_id, label."""
    release = open_release(version)
    _hidden_guard(release, "test/labels.parquet")
    return release.read_table("test_labels")


def load_truth(version: str | Path) -> pd.DataFrame:
    """Per-frame ground truth of the test episodes (robot and human pose, d_HR, behaviour phase)."""
    release = open_release(version)
    _hidden_guard(release, "test/truth.parquet")
    return release.read_table("test_truth")


def load_triggers(version: str | Path) -> pd.DataFrame:
    """The trigger index: snapshot_id, episode_id, trigger_type, trigger_value, frame, t (and label).

    A public export has no ``label`` column.
    """
    return open_release(version).read_table("test_triggers")
