"""Versioned dataset releases, in subpackages by job.

``versions`` (the presets and the seeds and ids derived from them) < ``card`` (data card, tool
metadata, figure) < ``audit`` (shortcut probes and the build's gate) < ``build`` (simulation,
executors, the writer). The public entry point is :func:`build_release` (``hint-gen dataset``
calls it; ``hint-data get --source regenerate`` calls it lazily).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


def build_release(version: str, out_dir: Path, **kwargs: Any) -> Path:
    """Write ``out_dir/hint-<version>/``; see :func:`generator.release.build.writer.build_release`."""
    from generator.release.build.writer import build_release as _build

    return _build(version, out_dir, **kwargs)


__all__ = ["build_release"]
