"""The hint-bench version, read from the installed package's metadata (written once, in pyproject.toml)."""

from __future__ import annotations

from functools import cache
from importlib.metadata import PackageNotFoundError, version

DISTRIBUTION = "hint-bench"


@cache
def package_version() -> str:
    """The installed ``hint-bench`` version, or ``"unknown"`` when the package is not installed."""
    try:
        return version(DISTRIBUTION)
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown"


__version__ = package_version()
"""The version as a module attribute, for the packages' lazy ``__version__``."""
