"""Where the shipped weights live: ``baselines/weights/<version>/<model>/``, one folder per dataset version.

Weights trained on one release version are meaningless on another world, so each dataset
version has its own folder. A dataset version without a folder of its own borrows the folder of
the registered version built from the same world config (``mini`` is a small ``2.0``: it uses
the ``2.0`` weights); an unregistered release (a fake or custom folder) and ``None`` use the
default version's.
"""

from __future__ import annotations

from pathlib import Path

WEIGHTS_ROOT = Path(__file__).resolve().parent / "weights"

# The baselines ship inside this package only, at no URL of their own: the paper's repository
# (github.com/valerio-bo/HINT-Bench) is not where this code lives, so their meta.json has no code_url.
CODE_URL = ""


def weights_version(data_version: str | None = None, root: Path | None = None) -> str:
    """The version folder under ``root`` (default :data:`WEIGHTS_ROOT`) that holds weights for ``data_version``."""
    from hint_data.registry import DEFAULT_VERSION, is_registered, versions

    root = WEIGHTS_ROOT if root is None else root
    version = DEFAULT_VERSION if data_version is None else str(data_version)
    if (root / version).is_dir():
        return version
    if not is_registered(version):
        return DEFAULT_VERSION
    table = versions()
    config = table[version].config
    for name, info in table.items():  # a sibling built from the same world (mini -> 2.0)
        if info.config == config and (root / name).is_dir():
            return name
    return version


def shipped_weights(name: str, data_version: str | None = None, root: Path | None = None) -> Path:
    """The folder of model ``name``'s shipped weights for dataset version ``data_version``."""
    root = WEIGHTS_ROOT if root is None else root
    return root / weights_version(data_version, root) / name
