"""The facts of a release's test set that a submission is checked and scored against.

Episodes (sorted ids and their frame counts), trigger snapshots and labels, read once through
:class:`hint_data.release.Release` so the layout is interpreted in one place. Episodes are
referred to by their index in :attr:`TestSet.episodes` ("codes") everywhere in hint_eval.
:func:`suffix_complete` tells which frames of each episode a set of rows covers to the episode's end
(the validator's MTCP coverage and the scorer's MTCP both use it).
"""

from __future__ import annotations

import dataclasses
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
    every_frame: bool = False  # public facts only (an export or a view): no trigger table, so every frame counts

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

    def public_view(self) -> TestSet:
        """This test set as its public export shows it: episodes, frames and noise levels; no labels or triggers.

        Validation against the view needs every frame of every test episode at each submitted
        noise level (docs/design.md section 11), so nothing it reports depends on hidden data.
        """
        return dataclasses.replace(self, labels=None, triggers=_no_triggers(), every_frame=True)


def _no_triggers() -> pd.DataFrame:
    """An empty trigger table with the columns of :attr:`TestSet.triggers`."""
    return pd.DataFrame({"snapshot_id": pd.Series(dtype=object), "episode_id": pd.Series(dtype=object),
                         "code": pd.Series(dtype=np.int64), "trigger_type": pd.Series(dtype=object),
                         "trigger_value": pd.Series(dtype=np.int64), "frame": pd.Series(dtype=np.int64),
                         "label": pd.Series(dtype=np.int8)})


def load_testset(data: str | Path | Release, public: bool = False) -> TestSet:
    """Read the test-set facts of release ``data`` (a version, a folder or an open :class:`Release`).

    ``public=True`` reads only what a public export holds (the test inputs' episode ids, frames
    and noise levels), even from a full release: the result is the same for every release with
    the same public export (see :meth:`TestSet.public_view`).
    """
    release = data if isinstance(data, Release) else open_release(data)
    use_truth = not public and release.path("test_truth").is_file()
    episodes, frames = _episode_frames(release, use_truth)
    offered = tuple(s for s in NOISE_LEVELS if release.path("test_lidar", noise=s).is_file()) or NOISE_LEVELS
    every_frame = public or (release.public and not release.path("test_triggers").is_file())
    if every_frame:  # section 11's public export withholds the trigger table and the labels
        return TestSet(version=release.version, root=release.root, episodes=episodes, frames=frames, labels=None,
                       triggers=_no_triggers(), noise_levels=offered, every_frame=True)
    labels = None
    if release.path("test_labels").is_file():
        lab = release.read_numpy_table("test_labels", columns=["episode_id", "label"]).set_index("episode_id")
        labels = lab["label"].reindex(episodes).to_numpy()
        labels = np.where(pd.isna(labels), -1, labels).astype(np.int8)
    return TestSet(version=release.version, root=release.root, episodes=episodes, frames=frames, labels=labels,
                   triggers=_trigger_table(release, episodes, labels), noise_levels=offered)


def _episode_frames(release: Release, use_truth: bool) -> tuple[np.ndarray, np.ndarray]:
    """Sorted episode ids and their frame counts, from the ground truth or from the reference noise's inputs."""
    fields = {} if use_truth else {"noise": REFERENCE_NOISE}
    frame_rows = release.read_numpy_table("test_truth" if use_truth else "test_lidar", columns=["episode_id", "frame"],
                                          **fields)
    per_episode = frame_rows.groupby("episode_id", sort=True)["frame"].max()
    episodes = per_episode.index.to_numpy(dtype=object).astype(str).astype(object)
    return np.asarray(episodes, dtype=object), per_episode.to_numpy(dtype=np.int64) + 1


def _trigger_table(release: Release, episodes: np.ndarray, labels: np.ndarray | None) -> pd.DataFrame:
    """The snapshots of ``test/triggers.parquet`` in :attr:`TestSet.triggers` form, sorted by trigger, then episode."""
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
    table.insert(2, "code", pd.Index(episodes).get_indexer(table["episode_id"]).astype(np.int64))
    if "label" in trig.columns:
        table["label"] = trig["label"].to_numpy(np.int8)
    elif labels is not None:
        table["label"] = labels[table["code"].to_numpy()]
    else:
        table["label"] = np.int8(-1)
    return table


def suffix_complete(code: np.ndarray, frame: np.ndarray, n_frames: np.ndarray) -> np.ndarray:
    """``(episodes, max frames + 1)`` bool: True at ``[e, f]`` when frames ``f .. F_e - 1`` of episode e have rows."""
    width = int(n_frames.max()) if n_frames.size else 0
    present = np.zeros((n_frames.size, width), bool)
    present[code, frame] = True
    present |= np.arange(width)[None, :] >= n_frames[:, None]  # frames past the end need no row
    gaps_from = np.cumsum((~present)[:, ::-1], axis=1)[:, ::-1]  # missing frames at f and after
    return np.concatenate([gaps_from == 0, np.ones((n_frames.size, 1), bool)], axis=1)
