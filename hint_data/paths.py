"""The one data root. ``HINT_DATA_HOME`` is read here and nowhere else."""

from __future__ import annotations

import os
from pathlib import Path

import platformdirs

ENV_VAR = "HINT_DATA_HOME"


def data_root() -> Path:
    """The folder that holds releases as ``hint-<version>/``: ``$HINT_DATA_HOME`` or the user data folder."""
    configured = os.environ.get(ENV_VAR)
    root = Path(configured).expanduser() if configured else Path(platformdirs.user_data_dir("hint-bench"))
    return root


def release_dir(version: str) -> Path:
    """Where release ``version`` lives (or will live) in the data root."""
    return data_root() / f"hint-{version}"
