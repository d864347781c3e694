"""What the cache holds of a release version: ``hint-data list`` and ``hint-data info`` print these."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hint_data.acquire import cache_state
from hint_data.errors import UnknownVersionError
from hint_data.integrity import VerifyReport
from hint_data.paths import release_dir
from hint_data.registry import VersionInfo, get_version
from hint_data.release import open_release


def cache_presence(version: str) -> str:
    """``"complete"`` (its manifest is there), ``"incomplete"`` (a folder without one) or ``"absent"``.

    Nothing is hashed (:func:`hint_data.acquire.cache_state` verifies)."""
    target = release_dir(version)
    if (target / "manifest.json").is_file():
        return "complete"
    return "incomplete" if target.exists() else "absent"


@dataclass(frozen=True)
class ReleaseStatus:
    """One version: its registry entry, its cache folder and state, the verify report and manifest if complete."""

    version: str
    info: VersionInfo | None  # None: a local release that is not in the registry
    path: Path
    cache: str  # "absent" | "incomplete" | "complete" (see acquire.cache_state)
    report: VerifyReport | None
    manifest: dict[str, Any] | None


def release_status(version: str) -> ReleaseStatus:
    """The status of ``version``; an unregistered name is refused unless the cache holds a folder of that name."""
    target = release_dir(version)
    try:
        info = get_version(version)
    except UnknownVersionError:
        if not target.exists():
            raise
        info = None
    state, report = cache_state(version)
    manifest = open_release(target).manifest if state == "complete" else None
    return ReleaseStatus(version, info, target, state, report, manifest)
