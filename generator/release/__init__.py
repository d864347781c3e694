"""Versioned dataset releases, in subpackages by job.

``versions`` (the presets and the seeds and ids derived from them) and ``options`` (how to build:
:class:`ReleaseOptions`) < ``card`` (data card, tool metadata, figure) < ``audit`` (shortcut probes
and the build's gate) < ``build`` (simulation, executors, the writer). The public entry point is
:func:`build_release` with a :class:`ReleaseOptions` (``hint-gen dataset`` calls it; ``hint-data get
--source regenerate`` calls it lazily).
"""

from __future__ import annotations

from pathlib import Path

from generator.release.options import ReleaseOptions


def build_release(version: str, out_dir: str | Path, options: ReleaseOptions | None = None) -> Path:
    """Write ``out_dir/hint-<version>/``; see :func:`generator.release.build.writer.build_release`."""
    from generator.release.build.writer import build_release as _build

    return _build(version, out_dir, options)


__all__ = ["ReleaseOptions", "build_release"]
