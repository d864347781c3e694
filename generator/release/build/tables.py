"""Arrow tables of a release, one builder per file (column names and dtypes of docs/design.md section 5)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pyarrow as pa

import schemas
from generator.episodes import PHASES

LAYOUT = schemas.layout()
STATE_COLUMNS: tuple[str, ...] = tuple(LAYOUT["lidar_state_columns"])
SKELETON_COLUMNS: tuple[str, ...] = tuple(
    LAYOUT["skeleton_column_format"].format(i) for i in range(LAYOUT["skeleton_columns_count"]))


@lru_cache(maxsize=8)
def _repeated_cached(values: tuple[str, ...], n_frames: int) -> pa.Array:
    return _repeated_strings_uncached(list(values), n_frames)


def _repeated_strings(values: list[str], n_frames: int) -> pa.Array:
    """Each of ``values`` repeated ``n_frames`` times, as a plain string column (cached: the test tables share it)."""
    return _repeated_cached(tuple(values), n_frames)


def _repeated_strings_uncached(values: list[str], n_frames: int) -> pa.Array:
    unique, codes = np.unique(np.array(values, dtype=object).astype(str), return_inverse=True)
    indices = pa.array(np.repeat(codes.astype(np.int32), n_frames))
    return pa.DictionaryArray.from_arrays(indices, pa.array(unique.tolist(), pa.string())).cast(pa.string())


def _keys(episode_ids: list[str], n_frames: int, rate_hz: int) -> dict[str, pa.Array]:
    frame = np.tile(np.arange(n_frames, dtype=np.int32), len(episode_ids))
    return {
        "episode_id": _repeated_strings(episode_ids, n_frames),
        "frame": pa.array(frame),
        "t": pa.array(frame / float(rate_hz)),
    }


def _columns(names: tuple[str, ...], values: np.ndarray) -> dict[str, pa.Array]:
    """Columns from a column-major (C, E, T) array (each row becomes one column without a copy)."""
    flat = np.ascontiguousarray(values).reshape(values.shape[0], -1)
    return {name: pa.array(flat[i]) for i, name in enumerate(names)}


def _split_label(splits: list[str], labels: np.ndarray, n_frames: int) -> dict[str, pa.Array]:
    return {"split": _repeated_strings(splits, n_frames),
            "label": pa.array(np.repeat(labels.astype(np.int8), n_frames))}


def lidar_table(episode_ids: list[str], lidar: np.ndarray, valid: np.ndarray, rate_hz: int,
                splits: list[str] | None = None, labels: np.ndarray | None = None,
                actions: np.ndarray | None = None) -> pa.Table:
    """LiDAR frames from column-major arrays: lidar (9, E, T), valid (E, T), actions (2, E, T).

    Columns: keys, [split, label], the 9 state columns (float32), track_valid, [a1, a2].
    """
    n_frames = lidar.shape[2]
    cols = _keys(episode_ids, n_frames, rate_hz)
    if splits is not None and labels is not None:
        cols.update(_split_label(splits, labels, n_frames))
    cols.update(_columns(STATE_COLUMNS, lidar.astype(np.float32, copy=False)))
    cols["track_valid"] = pa.array(valid.reshape(-1))
    if actions is not None:
        cols.update(_columns(tuple(LAYOUT["action_columns"]), actions.astype(np.float32, copy=False)))
    return pa.table(cols)


def skeleton_table(episode_ids: list[str], skeleton: np.ndarray, rate_hz: int, splits: list[str] | None = None,
                   labels: np.ndarray | None = None) -> pa.Table:
    """Skeleton frames from a column-major (135, E, T) array: keys, [split, label], k000..k134 (float32)."""
    n_frames = skeleton.shape[2]
    cols = _keys(episode_ids, n_frames, rate_hz)
    if splits is not None and labels is not None:
        cols.update(_split_label(splits, labels, n_frames))
    cols.update(_columns(SKELETON_COLUMNS, skeleton.astype(np.float32, copy=False)))
    return pa.table(cols)


def labels_table(episode_ids: list[str], labels: np.ndarray) -> pa.Table:
    """``test/labels.parquet``: episode_id, label (int8)."""
    return pa.table({"episode_id": pa.array(episode_ids, pa.string()), "label": pa.array(labels.astype(np.int8))})


def truth_table(episode_ids: list[str], robot_pose: np.ndarray, human_xy: np.ndarray, human_yaw: np.ndarray,
                d_hr: np.ndarray, phase: np.ndarray, rate_hz: int, commit_frame: np.ndarray | None = None) -> pa.Table:
    """``test/truth.parquet``: keys, ground-truth poses (float64; ``robot_pose`` (E, 3) per episode), d_HR,
    phase (name), and with ``commit_frame`` (E,) the episode's commitment frame on each of its rows (int32; 3.0)."""
    n_frames = human_yaw.shape[1]
    cols = _keys(episode_ids, n_frames, rate_hz)
    for i, name in enumerate(("x_R", "y_R", "yaw_R")):
        cols[name] = pa.array(np.repeat(robot_pose[:, i].astype(np.float64), n_frames))
    cols["x_H"] = pa.array(human_xy[..., 0].reshape(-1).astype(np.float64))
    cols["y_H"] = pa.array(human_xy[..., 1].reshape(-1).astype(np.float64))
    cols["yaw_H"] = pa.array(human_yaw.reshape(-1).astype(np.float64))
    cols["d_HR"] = pa.array(d_hr.reshape(-1).astype(np.float64))
    names = np.array(PHASES, dtype=object)
    cols["phase"] = pa.array(names[phase.reshape(-1).astype(np.int64)], pa.string())
    if commit_frame is not None:
        cols["commit_frame"] = pa.array(np.repeat(np.asarray(commit_frame, np.int32), n_frames))
    return pa.table(cols)
