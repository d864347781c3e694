"""Hostile submission files: small on disk, huge or slow once read (docs/leaderboard.md, issue 20).

A host checks a board's limits with them (``bench/bench_board_hostile.py``), and the tests of the
validator and the board use the same files. Each writes ``path`` and returns it.
"""

from __future__ import annotations

import zlib
from pathlib import Path

COLUMNS = ("episode_id", "frame", "noise", "p_adversarial", "p_collaborative", "p_neutral")


def parquet_bomb(path: Path, rows: int, episode: str = "e0") -> Path:
    """``rows`` identical rows in one zstd row group: a few hundred KB on disk, gigabytes once read."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    ids = pa.DictionaryArray.from_arrays(pa.array(np.zeros(rows, np.int32)), pa.array([episode]))
    table = pa.table({"episode_id": ids, "frame": pa.array(np.zeros(rows, np.int32)), "noise": np.zeros(rows),
                      "p_adversarial": np.full(rows, 0.2), "p_collaborative": np.full(rows, 0.3),
                      "p_neutral": np.full(rows, 0.5)})
    pq.write_table(table, path, compression="zstd", row_group_size=rows)
    return path


def csv_gz_bomb(path: Path, mib: int, episode: str = "e0") -> Path:
    """A gzipped CSV that inflates to ``mib`` MiB of identical rows (about 2,500 to 1)."""
    line = f"{episode},0,0.0,0.2,0.3,0.5\n".encode()
    chunk = line * ((1 << 20) // len(line))
    packer = zlib.compressobj(9, zlib.DEFLATED, 31)  # wbits 31: the gzip container
    with open(path, "wb") as handle:
        handle.write(packer.compress((",".join(COLUMNS) + "\n").encode()))
        for _ in range(mib):
            handle.write(packer.compress(chunk))
        handle.write(packer.flush())
    return path


def wide_csv(path: Path, columns: int, rows: int = 10, episode: str = "e0") -> Path:
    """A CSV with the six columns and ``columns - 6`` more: a small file that is slow to check column by column."""
    extra = columns - len(COLUMNS)
    header = ",".join([*COLUMNS, *(f"x{i}" for i in range(extra))])
    row = ",".join([episode, "0", "0.0", "0.2", "0.3", "0.5", *(["0"] * extra)])
    path.write_text(header + "\n" + "\n".join([row] * rows) + "\n")
    return path
