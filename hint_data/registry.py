"""The one registry of HINT-Bench release versions, read from ``schemas/versions.json``.

A version name is one token of letters, digits, dots, dashes and underscores (``1.0``,
``mini``). Each entry says how to regenerate the release (generator config, seed, episodes
per class) and where it can be downloaded (mirror URLs, the sha256 of the archive and of its
``manifest.json``). The file is read through :func:`schemas.versions`, the one reader that the
generator uses too; this module checks the entries and serves them.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache
from typing import Any

import schemas
from hint_data.errors import DataError, UnknownVersionError
from schemas.kit.suggest import did_you_mean

VERSION_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
_HEX64 = re.compile(r"^[0-9a-f]{64}$")
#: The version every command uses when none is given (``"$default"`` of versions.json).
DEFAULT_VERSION: str = schemas.default_version()


@dataclass(frozen=True)
class VersionInfo:
    """One release version of the registry."""

    name: str
    description: str
    episodes_per_class: dict[str, int]
    seed: int
    config: str
    mirrors: tuple[str, ...]
    archive_sha256: str | None
    archive_bytes: int | None
    manifest_sha256: str | None

    @property
    def archive_name(self) -> str:
        """File name of the hosted archive, ``hint-<version>.tar.gz``."""
        return archive_name(self.name)

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready view (for ``hint-data info --json`` and reports)."""
        return {
            "name": self.name,
            "description": self.description,
            "episodes_per_class": dict(self.episodes_per_class),
            "seed": self.seed,
            "config": self.config,
            "mirrors": list(self.mirrors),
            "archive_sha256": self.archive_sha256,
            "archive_bytes": self.archive_bytes,
            "manifest_sha256": self.manifest_sha256,
        }


def archive_name(version: str, public: bool = False) -> str:
    """``hint-<version>.tar.gz`` or ``hint-<version>-public.tar.gz``."""
    return f"hint-{version}{'-public' if public else ''}.tar.gz"


def _parse_entry(name: str, raw: Any) -> VersionInfo:
    where = f"schemas/versions.json entry {name!r}"
    if not VERSION_RE.match(name):
        raise DataError(f"{where}: a version name must match {VERSION_RE.pattern}. Rename the entry.")
    if not isinstance(raw, dict):
        raise DataError(f"{where} must be an object, got {type(raw).__name__}. Fix schemas/versions.json.")
    counts = raw.get("episodes_per_class")
    if not (isinstance(counts, dict) and counts and all(isinstance(v, int) and v > 0 for v in counts.values())):
        raise DataError(
            f"{where}: 'episodes_per_class' must map split names to positive integers, got {counts!r}. "
            f"Fix schemas/versions.json."
        )
    for key in ("archive_sha256", "manifest_sha256"):
        value = raw.get(key)
        if value is not None and not (isinstance(value, str) and _HEX64.match(value)):
            raise DataError(f"{where}: {key!r} must be null or 64 lowercase hex digits, got {value!r}.")
    mirrors = raw.get("mirrors", [])
    if not (isinstance(mirrors, list) and all(isinstance(m, str) for m in mirrors)):
        raise DataError(f"{where}: 'mirrors' must be a list of URL strings, got {mirrors!r}.")
    seed = raw.get("seed")
    if not isinstance(seed, int):
        raise DataError(f"{where}: 'seed' must be an integer, got {seed!r}. Fix schemas/versions.json.")
    size = raw.get("archive_bytes")
    return VersionInfo(
        name=name,
        description=str(raw.get("description", "")),
        episodes_per_class={str(k): int(v) for k, v in counts.items()},
        seed=seed,
        config=str(raw.get("config", "default")),
        mirrors=tuple(mirrors),
        archive_sha256=raw.get("archive_sha256"),
        archive_bytes=int(size) if isinstance(size, int) else None,
        manifest_sha256=raw.get("manifest_sha256"),
    )


@cache
def _table() -> dict[str, VersionInfo]:
    return {name: _parse_entry(name, entry) for name, entry in schemas.versions().items()}


def versions() -> dict[str, VersionInfo]:
    """Every registered version, by name (in the order of ``versions.json``)."""
    return dict(_table())


def is_registered(version: str) -> bool:
    """True when ``version`` is in the registry."""
    return version in _table()


def unknown_version_error(version: str) -> UnknownVersionError:
    """The error for an unregistered ``version``: a "did you mean" suggestion and the known list."""
    known = list(_table())
    hint = did_you_mean(version, known, cutoff=0.4)
    return UnknownVersionError(
        f"unknown dataset version {version!r}.{hint} Known versions: {', '.join(known)}. "
        f"Run 'hint-data list' to see them, or pass the path of a release folder."
    )


def get_version(version: str) -> VersionInfo:
    """The registry entry of ``version``; an unknown name raises :class:`UnknownVersionError`."""
    try:
        return _table()[str(version)]
    except KeyError:
        raise unknown_version_error(str(version)) from None
