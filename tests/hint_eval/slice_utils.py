"""A copy of the fake release whose truth records what the 3.0 world adds: a commitment frame and a robot pose
drawn per episode (test/truth.parquet ``commit_frame``, ``x_R``/``y_R`` varying), for the scenario-slice tests."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq


def commit_frames(n_episodes: int) -> np.ndarray:
    """The commitment frame of each episode (in episode-id order): 20, 30, 40, ... (2 s, 3 s, 4 s, ...)."""
    return 20 + 10 * np.arange(n_episodes)


def robot_offsets(n_episodes: int) -> np.ndarray:
    """The robot's x offset of each episode (m): 0.00, 0.05, 0.10, ... from the fake release's 3.0."""
    return 0.05 * np.arange(n_episodes)


def release_3_0_like(release: Path, dest: Path) -> Path:
    """Copy ``release`` to ``dest`` and rewrite its truth with ``commit_frame`` and a robot x per episode."""
    out = Path(dest) / release.name
    shutil.copytree(release, out)
    path = out / "test" / "truth.parquet"
    table = pq.read_table(path)
    ids = table["episode_id"].to_numpy(zero_copy_only=False).astype(str)
    episodes, code = np.unique(ids, return_inverse=True)
    commit = commit_frames(episodes.size)[code].astype(np.int32)
    x_r = table["x_R"].to_numpy() + robot_offsets(episodes.size)[code]
    table = table.set_column(table.schema.get_field_index("x_R"), "x_R", pa.array(x_r))
    table = table.append_column("commit_frame", pa.array(commit))
    pq.write_table(table.replace_schema_metadata(pq.read_schema(path).metadata), path)
    return out
