"""The registry of HINT-Bench release versions as hint_data serves them (``schemas/versions.json``).

The file is read and checked against ``schemas/versions.schema.json`` by :mod:`schemas.registry`,
the one reader that the generator uses too; one dataclass (:class:`VersionInfo`, which is
:class:`schemas.registry.ReleaseVersion`) and one id grammar (:data:`VERSION_RE`) serve both.
Each entry says how to regenerate the release (generator config, seed, episodes per class) and
where it can be downloaded (mirror URLs, the sha256 of the archive and of its ``manifest.json``).
This module turns the reader's errors into hint_data's and adds the "did you mean" of an unknown
version.
"""

from __future__ import annotations

from hint_data.errors import DataError, UnknownVersionError
from schemas import registry

VERSION_RE = registry.VERSION_RE
VersionInfo = registry.ReleaseVersion
archive_name = registry.archive_name
#: The version every command uses when none is given (``"$default"`` of versions.json).
DEFAULT_VERSION: str = registry.default_version()


def _table() -> dict[str, VersionInfo]:
    try:
        return registry.table()
    except registry.VersionsFileError as exc:
        raise DataError(str(exc)) from None


def versions() -> dict[str, VersionInfo]:
    """Every registered version, by name (in the order of ``versions.json``)."""
    return dict(_table())


def is_registered(version: str) -> bool:
    """True when ``version`` is in the registry."""
    return version in _table()


def unknown_version_error(version: str) -> UnknownVersionError:
    """The error for an unregistered ``version``: a "did you mean" suggestion and the known list."""
    return UnknownVersionError(f"{registry.unknown_version(version, list(_table()))} Run 'hint-data list' to see "
                               f"them, or pass the path of a release folder.")


def get_version(version: str) -> VersionInfo:
    """The registry entry of ``version``; an unknown name raises :class:`UnknownVersionError`."""
    try:
        return _table()[str(version)]
    except KeyError:
        raise unknown_version_error(str(version)) from None
