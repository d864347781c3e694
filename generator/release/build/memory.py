"""Give freed memory back to the operating system while a large release is written.

The writer frees what it gathers (row groups, chunk results) at once, but the allocators keep freed
pages for reuse: Arrow's pool and glibc's heap, where the small per-episode statistics that
outlive every chunk pin the heap's top. So a long build's footprint would be its high-water mark
plus that fragmentation, growing with the release; trimming after each chunk and each file keeps
it at what is actually held.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from functools import lru_cache
from typing import Any

import pyarrow as pa


@lru_cache(maxsize=1)
def _libc() -> Any:
    """glibc, or None where there is no ``malloc_trim`` (macOS, musl)."""
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name) if name else None
    except OSError:
        return None
    return libc if libc is not None and hasattr(libc, "malloc_trim") else None


def give_back() -> None:
    """Return the free pages of Arrow's memory pool and of the C heap to the operating system."""
    pa.default_memory_pool().release_unused()
    libc = _libc()
    if libc is not None:
        libc.malloc_trim(0)
