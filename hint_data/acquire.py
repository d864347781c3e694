"""Get a release into the data root: a verified cached copy, a download, or a regeneration.

``source="auto"`` uses a verified copy in ``<root>/hint-<V>/`` if there is one; else it
downloads from the registry's mirrors (or ``url``); else it regenerates with the generator.
Every path ends with a full verification against the release manifest. New data is built or
extracted in a temporary folder inside the data root (``.tmp-hint-<V>-*``) and renamed to
``hint-<V>/`` only when complete and verified, so an interrupted or failed ``get`` leaves the
cache as it was.
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from hint_data.archive import safe_extract
from hint_data.download import check_sha256, check_url, download, published_sha256
from hint_data.errors import (
    ChecksumError,
    CorruptFileError,
    DownloadError,
    InvalidParameterError,
    RegenerateError,
    ReleaseNotFoundError,
    UnsafeFileError,
)
from hint_data.integrity import VerifyReport, verify_open_release
from hint_data.params import SOURCE, check
from hint_data.paths import data_root, release_dir
from hint_data.registry import VERSION_RE, VersionInfo, archive_name, get_version, is_registered
from hint_data.release import open_release
from schemas.kit.params import Matches, Param

VERSION = Param("version", Matches(VERSION_RE.pattern, "a version id like '1.0' or 'mini' (letters, digits, '.', '_' "
                                                       "and '-', starting with a letter or a digit)"),
                caller="get", fix="'hint-data list' shows the registered versions; another one needs --url.")
_FAILED = (DownloadError, ChecksumError, UnsafeFileError, CorruptFileError, ReleaseNotFoundError)


@dataclass
class Acquired:
    """Where a release is and how it got there."""

    version: str
    path: Path
    how: str  # "cache" | "download" | "regenerate"
    detail: str
    report: VerifyReport
    notes: list[str] = field(default_factory=list)

    def describe(self) -> str:
        """One line for the CLI."""
        verb = {"cache": "found in the cache", "download": "downloaded", "regenerate": "regenerated"}[self.how]
        return (
            f"Release {self.version!r} is at {self.path} ({verb}: {self.detail}; verified "
            f"{self.report.files_checked} files, {self.report.bytes_checked / 1e6:.1f} MB)."
        )


def cache_state(version: str) -> tuple[str, VerifyReport | None]:
    """``("absent" | "incomplete" | "complete", report)`` of ``<root>/hint-<version>/`` (report when complete)."""
    target = release_dir(version)
    if not target.exists():
        return "absent", None
    try:
        release = open_release(target)
    except ReleaseNotFoundError:
        return "incomplete", None
    try:
        return "complete", verify_open_release(release)
    except CorruptFileError:
        return "incomplete", None


def _staging(version: str) -> Path:
    root = data_root()
    root.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".tmp-hint-{version}-", dir=root))


def _install(built: Path, version: str, info: VersionInfo | None, how: str, notes: list[str]) -> VerifyReport:
    """Verify the release in ``built`` and rename it to ``<root>/hint-<version>``."""
    fix = (
        "Nothing was installed. Try another mirror (--url) or --source regenerate."
        if how == "download" else "Nothing was installed. Report this as a generator bug."
    )
    release = open_release(built)
    report = verify_open_release(release)
    report.raise_if_failed(fix)
    if release.version != version:
        raise ChecksumError(
            f"the {how}ed release says it is version {release.version!r}, but {version!r} was asked for. {fix}"
        )
    if info is not None and info.manifest_sha256 and report.manifest_sha256 != info.manifest_sha256:
        message = (
            f"the manifest of the {how}ed release {version!r} has sha256 {report.manifest_sha256}, but the registry "
            f"records {info.manifest_sha256}: this is not the published data."
        )
        if how == "download":
            raise ChecksumError(f"{message} {fix}")
        notes.append(
            f"warning: {message} Regeneration is byte-identical only with the same package versions and machine; "
            f"compare the manifests before comparing results with published numbers."
        )
    target = release_dir(version)
    old_holder = None
    if target.exists() or target.is_symlink():
        old_holder = Path(tempfile.mkdtemp(prefix=f".old-hint-{version}-", dir=target.parent))
        target.replace(old_holder / "old")
        notes.append(f"replaced the previous copy at {target}")
    try:
        built.replace(target)
    except OSError:
        if old_holder is not None:
            (old_holder / "old").replace(target)
        raise
    finally:
        if old_holder is not None:
            shutil.rmtree(old_holder, ignore_errors=True)
    report.root = target
    return report


def _download_one(
    version: str, url: str, digest: str, digest_source: str, info: VersionInfo | None, notes: list[str],
    progress: bool, retries: int, timeout: float,
) -> VerifyReport:
    incoming = data_root() / ".incoming"
    archive = incoming / archive_name(version)
    download(url, archive, digest, progress=progress, retries=retries, timeout=timeout, digest_source=digest_source)
    staging = _staging(version)
    try:
        built = safe_extract(archive, staging, f"hint-{version}")
        return _install(built, version, info, "download", notes)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        archive.unlink(missing_ok=True)


def _regenerate(version: str, info: VersionInfo, notes: list[str], progress: bool, workers: int | None) -> VerifyReport:
    from schemas.kit.extras import require_extra

    require_extra("sim", "pymunk", "gymnasium", "stable_baselines3", "torch", "yaml",
                  what=f"regenerating release {version!r}")
    try:
        from generator.errors import GeneratorError
        from generator.release import ReleaseOptions, build_release
    except ImportError as exc:
        raise RegenerateError(
            f"cannot regenerate {version!r}: the generator's release writer is not available ({exc}). Install the "
            f"full hint-bench package, or download the release with --url URL."
        ) from None
    staging = _staging(version)
    try:
        try:
            # counts and seeds come from the same schemas/versions.json entry (the generator reads it too)
            built = build_release(version, staging, ReleaseOptions(workers=workers, progress=progress))
        except GeneratorError as exc:
            raise RegenerateError(f"regenerating release {version!r} failed: {exc}") from None
        return _install(Path(built), version, info, "regenerate", notes)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def obtain(
    version: str, source: str = "auto", url: str | None = None, sha256: str | None = None, *,
    progress: bool = True, workers: int | None = None, retries: int = 3, timeout: float = 30.0,
) -> Acquired:
    """Make release ``version`` available and verified in the data root; say how (see :func:`get`)."""
    check(SOURCE, source, "get")
    version = str(version)
    check(VERSION, version, "get")
    if sha256 is not None and url is None:
        raise InvalidParameterError("The 'sha256' parameter of get needs 'url': it is the digest of that URL.")
    if url is not None and source == "regenerate":
        raise InvalidParameterError("The 'url' parameter of get cannot be used with source='regenerate'.")
    info = get_version(version) if (url is None or is_registered(version)) else None
    notes: list[str] = []

    if source == "auto" and url is None:
        state, report = cache_state(version)
        if state == "complete" and report is not None and report.ok:
            return Acquired(version, release_dir(version), "cache", "its files match manifest.json", report)
        if state != "absent":
            notes.append(f"the copy at {release_dir(version)} is {state if state != 'complete' else 'damaged'}; "
                         f"fetching a new one")

    if url is not None:
        check_url(url)
        if sha256 is not None:
            digest, digest_source = check_sha256(sha256, "--sha256"), "--sha256"
        else:
            digest, digest_source = published_sha256(url, timeout=timeout), f"published ({url}.sha256)"
        report = _download_one(version, url, digest, digest_source, info, notes, progress, retries, timeout)
        return Acquired(version, release_dir(version), "download", f"from {url}, sha256 checked", report, notes)

    info = info or get_version(version)  # None only for an unregistered version with a url, handled above
    if source in ("auto", "download"):
        downloaded = _from_mirrors(version, info, source, notes, progress, retries, timeout)
        if downloaded is not None:
            return downloaded

    report = _regenerate(version, info, notes, progress, workers)
    # describe what was built (the manifest), not what was asked for
    manifest = open_release(report.root).manifest
    seeds = manifest.get("seeds") if isinstance(manifest.get("seeds"), dict) else {}
    built = manifest.get("episodes_per_class") if isinstance(manifest.get("episodes_per_class"), dict) else {}
    counts = ", ".join(f"{n} {split}" for split, n in sorted((built or info.episodes_per_class).items(), reverse=True))
    detail = f"generator config {info.config!r}, seed {seeds.get('base', info.seed)}, {counts} episodes per class"
    return Acquired(version, release_dir(version), "regenerate", detail, report, notes)


def _from_mirrors(
    version: str, info: VersionInfo, source: str, notes: list[str], progress: bool, retries: int, timeout: float,
) -> Acquired | None:
    """Try the registry's mirrors in order; None when ``source="auto"`` should fall back to regeneration."""
    failures: list[str] = []
    if info.mirrors and not info.archive_sha256:
        failures.append("the registry lists mirrors but no archive_sha256, so nothing can be verified")
    elif info.archive_sha256:
        for mirror in info.mirrors:
            try:
                report = _download_one(version, mirror, info.archive_sha256, "registry's", info, notes,
                                       progress, retries, timeout)
                return Acquired(version, release_dir(version), "download", f"from {mirror}, sha256 checked",
                                report, notes)
            except _FAILED as exc:
                failures.append(str(exc))
    if source == "download":
        why = " ".join(failures) if failures else f"the registry has no mirror for {version!r}"
        raise DownloadError(
            f"could not download release {version!r}: {why}. Pass --url URL (and --sha256 HEX) of a hosted "
            f"archive, or run 'hint-data get {version} --source regenerate'."
        )
    notes.extend(f"mirror failed: {f}" for f in failures)
    if not info.mirrors:
        notes.append(f"no download mirror is registered for {version!r}; regenerating with the generator")
    return None


def get(
    version: str, source: str = "auto", url: str | None = None, sha256: str | None = None, *,
    progress: bool = True, workers: int | None = None,
) -> Path:
    """Return the folder of a verified copy of release ``version``, fetching it first if needed.

    ``source``: ``"auto"`` (verified cache, else download, else regenerate), ``"download"`` or
    ``"regenerate"``. ``url`` downloads that archive instead of the registry's mirrors; it is
    checked against ``sha256`` or, if None, against the ``.sha256`` file published beside it.

    Example::

        path = hint_data.get("mini")            # regenerates on first use (no public mirror yet)
        path = hint_data.get("1.0", url="https://example.org/hint-1.0.tar.gz")
    """
    return obtain(version, source, url, sha256, progress=progress, workers=workers).path

