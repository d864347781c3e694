"""Per-episode arrays of a release's tables and the causal windows models are fed.

:class:`Episodes` holds one split (or one test noise level) as dense arrays, episodes by frames.
:func:`causal_windows` cuts, for every frame, the window of the ``W`` frames that end at it,
front-padded with zeros (``valid`` False) where the episode is younger; it uses numpy stride
tricks, so only the windows of one batch are ever materialised.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, replace

import numpy as np
import pandas as pd

from hint_data.errors import CorruptFileError
from hint_data.params import SPLIT, check
from hint_data.release import SKELETON_COLUMNS, STATE_COLUMNS, Release

SPLITS: tuple[str, ...] = ("train", "val", "test")


@dataclass(frozen=True)
class Episodes:
    """``E`` episodes as dense arrays of ``T`` frames (the longest episode; shorter ones are padded).

    Attributes:
        episode_id: (E,) str.
        lidar: (E, T, 9) float32 LiDAR state (NaN replaced by 0).
        skeleton: (E, T, 135) float32 skeleton keypoints, or None when not loaded.
        present: (E, T) bool, True where the frame exists in the episode.
        label: (E,) int64 labels, or None for unlabelled test inputs.
        track_valid: (E, T) bool, the tracker's flag (False where the person was not tracked).
        spatial_triggers: the release's spatial trigger distances in m (3.0 has no 1 m trigger), which
            :mod:`hint_data.triggers` cuts the trigger snapshots at; None: the layout's (1-5 m).
    """

    episode_id: np.ndarray
    lidar: np.ndarray | None
    skeleton: np.ndarray | None
    present: np.ndarray
    label: np.ndarray | None = None
    track_valid: np.ndarray | None = None
    spatial_triggers: tuple[int, ...] | None = None

    @property
    def n_episodes(self) -> int:
        return int(self.present.shape[0])

    @property
    def n_frames(self) -> int:
        return int(self.present.shape[1])

    @property
    def lengths(self) -> np.ndarray:
        """(E,) number of frames of each episode."""
        return self.present.sum(axis=1)

    def select(self, index: np.ndarray | slice) -> Episodes:
        """The episodes ``index`` only."""

        def pick(a: np.ndarray | None) -> np.ndarray | None:
            return None if a is None else a[index]

        return Episodes(
            episode_id=self.episode_id[index], lidar=pick(self.lidar), skeleton=pick(self.skeleton),
            present=self.present[index], label=pick(self.label), track_valid=pick(self.track_valid),
            spatial_triggers=self.spatial_triggers,
        )


def _dense(df: pd.DataFrame, columns: tuple[str, ...], ids: np.ndarray, inverse: np.ndarray,
           frames: np.ndarray, n_frames: int) -> np.ndarray:
    out = np.zeros((len(ids), n_frames, len(columns)), np.float32)
    values = df[list(columns)].to_numpy(dtype=np.float32, na_value=np.nan)
    out[inverse, frames] = np.nan_to_num(values, nan=0.0, posinf=0.0, neginf=0.0)
    return out


def episodes_from_tables(lidar: pd.DataFrame | None, skeleton: pd.DataFrame | None) -> Episodes:
    """Build :class:`Episodes` from a LiDAR and/or skeleton table (rows: episode_id, frame, ...).

    Episodes keep the order in which they first appear; frames are placed by their ``frame``
    number, so row order does not matter. Both tables must hold the same episodes.
    """
    base = lidar if lidar is not None else skeleton
    if base is None:
        raise ValueError("episodes_from_tables needs a lidar or a skeleton table")
    ids, first, inverse = np.unique(base["episode_id"].astype(str).to_numpy(), return_index=True,
                                    return_inverse=True)
    order = np.argsort(first)  # first-appearance order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    ids, inverse = ids[order], rank[inverse]
    frames = base["frame"].to_numpy(dtype=np.int64)
    n_frames = int(frames.max()) + 1 if len(frames) else 0
    present = np.zeros((len(ids), n_frames), bool)
    present[inverse, frames] = True
    label = None
    if "label" in base.columns:
        label = np.zeros(len(ids), np.int64)
        label[inverse] = base["label"].to_numpy(dtype=np.int64)
    lid = track = skel = None
    if lidar is not None:
        lid = _dense(lidar, STATE_COLUMNS, ids, inverse, frames, n_frames)
        if "track_valid" in lidar.columns:
            track = np.zeros((len(ids), n_frames), bool)
            track[inverse, frames] = lidar["track_valid"].to_numpy(dtype=bool)
    if skeleton is not None:
        s_ids = skeleton["episode_id"].astype(str).to_numpy()
        position = {e: i for i, e in enumerate(ids)}
        try:
            s_inv = np.fromiter((position[e] for e in s_ids), np.int64, len(s_ids))
        except KeyError as exc:
            raise CorruptFileError(
                f"skeleton table holds episode {exc.args[0]!r} that the lidar table lacks; expected both tables "
                f"to hold the same episodes. Run 'hint-data verify' on the release."
            ) from None
        skel = _dense(skeleton, SKELETON_COLUMNS, ids, s_inv, skeleton["frame"].to_numpy(np.int64), n_frames)
    return Episodes(episode_id=ids, lidar=lid, skeleton=skel, present=present, label=label, track_valid=track)


def load_split(release: Release, split: str, modalities: tuple[str, ...] = ("lidar", "skeleton")) -> Episodes:
    """The ``split`` (train | val | test) episodes of the release's ``train/`` tables, with its spatial triggers."""
    check(SPLIT, split, "load_split")
    filt = [("split", "==", split)]
    lidar = skeleton = None
    if "lidar" in modalities:
        lidar = _read(release, "train_lidar", filt)
    if "skeleton" in modalities:
        skeleton = _read(release, "train_skeleton", filt)
    return replace(episodes_from_tables(lidar, skeleton), spatial_triggers=release.spatial_triggers)


def load_test_inputs(release: Release, noise: float, modalities: tuple[str, ...] = ("lidar", "skeleton")) -> Episodes:
    """The test episodes' model inputs at noise level ``noise`` (``test/noise-<sigma>/``)."""
    lidar = _read(release, "test_lidar", None, noise=noise) if "lidar" in modalities else None
    skeleton = _read(release, "test_skeleton", None, noise=noise) if "skeleton" in modalities else None
    return episodes_from_tables(lidar, skeleton)


def _read(release: Release, key: str, filters, **fields) -> pd.DataFrame:
    import pyarrow.parquet as pq

    path = release.path(key, **fields)
    if not path.is_file() or filters is None:
        return release.read_numpy_table(key, **fields)
    return pq.read_table(path, filters=filters).to_pandas()


def _padded(a: np.ndarray, window: int) -> np.ndarray:
    pad = np.zeros((a.shape[0], window - 1, *a.shape[2:]), a.dtype)
    return np.concatenate([pad, a], axis=1)


def window_view(a: np.ndarray, window: int) -> np.ndarray:
    """(E, T, ...) -> read-only view (E, T, window, ...) of the windows ending at each frame (front zeros)."""
    view = np.lib.stride_tricks.sliding_window_view(_padded(a, window), window, axis=1)
    return np.moveaxis(view, -1, 2)  # sliding axis is appended last; put it right after T


def causal_windows(
    episodes: Episodes, window: int, keys: tuple[str, ...] = ("lidar", "skeleton"), batch_size: int = 4096,
) -> Iterator[tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]]:
    """Yield ``(episode_index, frame, batch)`` for every present frame of every episode, in batches.

    ``batch`` holds the requested ``keys`` as (B, window, F) float32 and ``valid`` (B, window)
    bool; the window of frame ``f`` is frames ``f - window + 1 .. f`` (front padded, valid False).
    """
    views = {k: window_view(getattr(episodes, k), window) for k in keys if getattr(episodes, k) is not None}
    missing = [k for k in keys if k not in views]
    if missing:
        raise ValueError(f"episodes were loaded without {', '.join(missing)}")
    valid_view = window_view(episodes.present, window)
    e_idx, f_idx = np.nonzero(episodes.present)
    for start in range(0, len(e_idx), batch_size):
        e, f = e_idx[start : start + batch_size], f_idx[start : start + batch_size]
        batch = {k: np.ascontiguousarray(v[e, f]) for k, v in views.items()}
        batch["valid"] = np.ascontiguousarray(valid_view[e, f])
        yield e, f, batch
