"""Versioned dataset releases: presets, simulation in worker processes, writer, triggers, data card.

The public entry point is :func:`build_release` (``hint-gen dataset`` calls it; ``hint-data get
--source regenerate`` calls it lazily).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


def build_release(version: str, out_dir: Path, **kwargs: Any) -> Path:
    """Write ``out_dir/hint-<version>/``; see :func:`generator.release.writer.build_release`."""
    from generator.release.writer import build_release as _build

    return _build(version, out_dir, **kwargs)


__all__ = ["build_release"]
