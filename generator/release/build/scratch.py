"""Chunk results spilled to disk while a release is built, read back episode by episode.

The writer keeps only small per-episode statistics in memory; the sensor arrays of every chunk go
to ``.npy`` files in a scratch folder inside the partial release (removed before the manifest is
written) and come back one row group at a time, in the order the table needs (the test set's
rows are sorted by opaque id, across chunks). So memory stays flat as a release grows.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np


class Scratch:
    """``.npy`` files ``<chunk>-<name>.npy`` in ``folder``."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)

    def _path(self, chunk: int, name: str) -> Path:
        return self.folder / f"{chunk}-{name}.npy"

    def put(self, chunk: int, arrays: dict[str, np.ndarray]) -> None:
        """Store the arrays of chunk ``chunk``."""
        for name, array in arrays.items():
            np.save(self._path(chunk, name), np.ascontiguousarray(array), allow_pickle=False)

    def gather(self, name: str, chunks: np.ndarray, positions: np.ndarray, axis: int) -> np.ndarray:
        """Episodes ``(chunks[i], positions[i])`` of array ``name``, stacked in that order along ``axis``
        (the episode axis: 1 for column-major ``(C, E, T)`` arrays, else 0)."""
        chunks, positions = np.asarray(chunks), np.asarray(positions)
        out: np.ndarray | None = None
        for chunk in np.unique(chunks):
            mask = chunks == chunk
            stored = np.load(self._path(int(chunk), name), mmap_mode="r", allow_pickle=False)
            block = np.take(stored, positions[mask], axis=axis)
            del stored  # unmap at once: mapped pages count as this process's memory
            if out is None:
                shape = list(block.shape)
                shape[axis] = len(chunks)
                out = np.empty(shape, block.dtype)
            index: list[slice | np.ndarray] = [slice(None)] * out.ndim
            index[axis] = mask
            out[tuple(index)] = block
        if out is None:
            raise ValueError(f"no episodes asked of {name!r}")
        return out

    def remove(self) -> None:
        """Delete the scratch folder."""
        shutil.rmtree(self.folder, ignore_errors=True)
