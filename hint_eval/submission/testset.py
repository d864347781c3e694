"""The facts of a release's test set that a submission is checked and scored against.

Episodes (sorted ids and their frame counts), trigger snapshots and labels, read once through
:class:`hint_data.release.Release` so the layout is interpreted in one place. Episodes are
referred to by their index in :attr:`TestSet.episodes` ("codes") everywhere in hint_eval.
:func:`suffix_complete` tells which frames of each episode a set of rows covers to the episode's end
(the validator's MTCP coverage and the scorer's MTCP both use it).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc

import schemas
from hint_data.release import Release, open_release

LAYOUT = schemas.layout()
LABELS: tuple[str, ...] = tuple(LAYOUT["labels"])
NOISE_LEVELS: tuple[float, ...] = tuple(float(s) for s in LAYOUT["noise_levels"])
REFERENCE_CONDITION: tuple[tuple[str, int], ...] = tuple((t, int(v)) for t, v in LAYOUT["reference_condition"])
REFERENCE_NOISE: float = float(LAYOUT["reference_noise"])
RATE_HZ: int = int(LAYOUT["rate_hz"])


@dataclass(frozen=True)
class TestSet:
    """What a submission for one release must cover.

    ``triggers`` has one row per snapshot: ``snapshot_id, episode_id, code, trigger_type,
    trigger_value, frame, label`` (label -1 when the release is public and carries none).
    """

    __test__ = False  # not a pytest class

    version: str
    root: Path
    episodes: np.ndarray  # sorted episode ids (object array of str)
    frames: np.ndarray  # int64 frame count of each episode, aligned with ``episodes``
    labels: np.ndarray | None  # int8 label of each episode, or None for a public release
    triggers: pd.DataFrame
    noise_levels: tuple[float, ...]
    every_frame: bool = False  # a public export: no trigger table, so a submission covers every frame

    @property
    def n_episodes(self) -> int:
        return len(self.episodes)

    def codes(self, episode_ids: pa.Array | pa.ChunkedArray | np.ndarray) -> np.ndarray:
        """Index of each id in :attr:`episodes` (hash lookup in pyarrow); -1 for an id that is not a test episode."""
        ids = episode_ids if isinstance(episode_ids, pa.Array | pa.ChunkedArray) else pa.array(episode_ids, pa.string())
        if pa.types.is_dictionary(ids.type):
            ids = ids.cast(pa.string())
        found = pc.index_in(ids, value_set=pa.array(list(self.episodes), pa.string()))
        return found.fill_null(-1).to_numpy(zero_copy_only=False).astype(np.int64)

    @property
    def complete_rows(self) -> int:
        """Rows of a complete submission at one noise level (every frame of every episode)."""
        return int(self.frames.sum())


def load_testset(data: str | Path | Release) -> TestSet:
    """Read the test-set facts of release ``data`` (a version, a folder or an open :class:`Release`)."""
    release = data if isinstance(data, Release) else open_release(data)
    counts_source = "test_truth" if release.path("test_truth").is_file() else "test_lidar"
    fields = {} if counts_source == "test_truth" else {"noise": REFERENCE_NOISE}
    frame_rows = release.read_numpy_table(counts_source, columns=["episode_id", "frame"], **fields)
    per_episode = frame_rows.groupby("episode_id", sort=True)["frame"].max()
    episodes = per_episode.index.to_numpy(dtype=object).astype(str).astype(object)
    frames = per_episode.to_numpy(dtype=np.int64) + 1

    labels = None
    if release.path("test_labels").is_file():
        lab = release.read_numpy_table("test_labels", columns=["episode_id", "label"]).set_index("episode_id")
        labels = lab["label"].reindex(episodes).to_numpy()
        labels = np.where(pd.isna(labels), -1, labels).astype(np.int8)

    every_frame = release.public and not release.path("test_triggers").is_file()
    if every_frame:  # section 11's public export withholds the trigger table
        trig = pd.DataFrame({"snapshot_id": pd.Series(dtype=str), "episode_id": pd.Series(dtype=str),
                             "trigger_type": pd.Series(dtype=str), "trigger_value": pd.Series(dtype=np.int64),
                             "frame": pd.Series(dtype=np.int64)})
    else:
        trig = release.read_numpy_table("test_triggers")
    trig["episode_id"] = trig["episode_id"].astype(str)
    trig = trig.sort_values(["trigger_type", "trigger_value", "episode_id"], kind="stable").reset_index(drop=True)
    table = pd.DataFrame(
        {
            "snapshot_id": trig["snapshot_id"].astype(str).to_numpy(),
            "episode_id": trig["episode_id"].to_numpy(),
            "trigger_type": trig["trigger_type"].astype(str).to_numpy(),
            "trigger_value": trig["trigger_value"].to_numpy(np.int64),
            "frame": trig["frame"].to_numpy(np.int64),
        }
    )
    known = pd.Index(episodes)
    table.insert(2, "code", known.get_indexer(table["episode_id"]).astype(np.int64))
    if "label" in trig.columns:
        table["label"] = trig["label"].to_numpy(np.int8)
    elif labels is not None:
        table["label"] = labels[table["code"].to_numpy()]
    else:
        table["label"] = np.int8(-1)

    offered = tuple(s for s in NOISE_LEVELS if release.path("test_lidar", noise=s).is_file()) or NOISE_LEVELS
    return TestSet(
        version=release.version,
        root=release.root,
        episodes=np.asarray(episodes, dtype=object),
        frames=frames,
        labels=labels,
        triggers=table,
        noise_levels=offered,
        every_frame=every_frame,
    )


def suffix_complete(code: np.ndarray, frame: np.ndarray, n_frames: np.ndarray) -> np.ndarray:
    """``(episodes, max frames + 1)`` bool: True at ``[e, f]`` when frames ``f .. F_e - 1`` of episode e have rows."""
    width = int(n_frames.max()) if n_frames.size else 0
    present = np.zeros((n_frames.size, width), bool)
    present[code, frame] = True
    present |= np.arange(width)[None, :] >= n_frames[:, None]  # frames past the end need no row
    gaps_from = np.cumsum((~present)[:, ::-1], axis=1)[:, ::-1]  # missing frames at f and after
    return np.concatenate([gaps_from == 0, np.ones((n_frames.size, 1), bool)], axis=1)
