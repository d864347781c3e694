"""``hint-data list``, ``info``, ``verify``, ``get``, ``pack`` and ``export-public``: argument parsing only.

Each command parses its arguments and calls a library function; a :class:`DataError` becomes
click's one-paragraph ``Error: ...`` and exit code 1 (usage errors exit 2).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from hint_data.cli import reported
from hint_data.params import SOURCES
from hint_data.registry import DEFAULT_VERSION


def _short(digest: str | None) -> str:
    return digest[:12] + "…" if digest else "-"


def _mb(size: int) -> str:
    return f"{size / 1e6:.1f} MB"


@click.command("list")
@click.option("--json", "as_json", is_flag=True, help="Print the registry as JSON.")
@reported
def list_command(as_json: bool) -> None:
    """Show every registered release version and whether it is in the cache."""
    from hint_data.registry import versions
    from hint_data.status import cache_presence

    rows = []
    for name, info in versions().items():
        state = cache_presence(name)
        rows.append((info, "-" if state == "absent" else state))
    if as_json:
        click.echo(json.dumps([{**info.as_dict(), "cache": cached} for info, cached in rows], indent=2))
        return
    click.echo(f"{'version':<9} {'train/test per class':<21} {'seed':>4}  {'mirrors':>7}  {'archive sha256':<14} cache")
    for info, cached in rows:
        counts = "/".join(str(info.episodes_per_class.get(s, "?")) for s in ("train", "test"))
        click.echo(f"{info.name:<9} {counts:<21} {info.seed:>4}  {len(info.mirrors):>7}  "
                   f"{_short(info.archive_sha256):<14} {cached}")
    click.echo("\n'hint-data info VERSION' shows one; 'hint-data get VERSION' fetches it (no public mirror is "
               "registered yet, so get regenerates).")


def _contents(manifest: dict[str, Any]) -> list[str]:
    files = manifest.get("files", [])
    total = sum(f.get("size", 0) for f in files)
    lines = [f"{len(files)} files, {_mb(total)}"]
    for entry in files:
        if entry.get("rows") is not None:
            lines.append(f"{entry['path']}: {entry['rows']} rows, {_mb(entry['size'])}")
    snapshots = [f for f in files if f["path"].endswith(".pkl")]
    if snapshots:
        lines.append(f"snapshots: {len(snapshots)} .pkl files, {_mb(sum(f['size'] for f in snapshots))}")
    if manifest.get("episodes_per_class"):
        lines.append(f"episodes per class: {json.dumps(manifest['episodes_per_class'], sort_keys=True)}")
    for key, value in sorted((manifest.get("counts") or {}).items()):
        text = json.dumps(value, sort_keys=True)
        lines.append(f"{key}: {text if len(text) <= 100 else text[:97] + '... (see --json)'}")
    return lines


@click.command("info")
@click.argument("version", default=DEFAULT_VERSION)
@click.option("--json", "as_json", is_flag=True, help="Print the information as JSON.")
@reported
def info_command(version: str, as_json: bool) -> None:
    """Show one release version: registry entry, sizes, counts, and whether the cached copy verifies."""
    from hint_data.status import release_status

    status = release_status(version)
    info, target, state, report, manifest = status.info, status.path, status.cache, status.report, status.manifest
    if as_json:
        click.echo(json.dumps({
            "registry": info.as_dict() if info else None, "path": str(target), "cache": state,
            "verify": report.as_dict() if report else None,
            "manifest": {k: v for k, v in manifest.items() if k != "files"} if manifest else None,
        }, indent=2, default=str))
        return
    if info is None:
        click.echo(f"version      {version} (not in the registry: a local release)")
    else:
        per_class = ", ".join(f"{n} {s}" for s, n in info.episodes_per_class.items())
        click.echo(f"version      {info.name}: {info.description}")
        click.echo(f"regenerate   generator config {info.config!r}, seed {info.seed}, {per_class} episodes per class")
        click.echo(f"mirrors      {', '.join(info.mirrors) or '(none registered: get regenerates)'}")
        size = _mb(info.archive_bytes) if info.archive_bytes else "-"
        click.echo(f"archive      {info.archive_name}, sha256 {info.archive_sha256 or '-'}, {size}")
        click.echo(f"manifest     sha256 {info.manifest_sha256 or '- (not published)'}")
    click.echo(f"cache        {target}: {state}")
    if report is not None:
        verdict = "verified" if report.ok else f"NOT verified ({len(report.problems)} problems: run 'hint-data verify')"
        click.echo(f"             {verdict}; public export: {'yes' if report.public else 'no'}")
        if info is not None and info.manifest_sha256:
            same = "matches" if report.manifest_sha256 == info.manifest_sha256 else "DIFFERS FROM"
            click.echo(f"             manifest sha256 {report.manifest_sha256} {same} the registry")
    if manifest is not None:
        for line in _contents(manifest):
            click.echo(f"contents     {line}")
    elif state != "complete":
        click.echo(f"             run 'hint-data get {version}' to fetch it")


@click.command("verify")
@click.argument("version_or_dir", default=DEFAULT_VERSION)
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON.")
@reported
def verify_command(version_or_dir: str, as_json: bool) -> None:
    """Re-hash every file of a release (a version or a folder) against its manifest."""
    from hint_data.integrity import verify_release

    report = verify_release(version_or_dir)
    if as_json:
        click.echo(json.dumps(report.as_dict(), indent=2))
    else:
        for problem in report.problems:
            click.echo(problem.describe())
        click.echo(report.summary())
    if not report.ok:
        raise click.ClickException(
            f"release {report.version!r} in {report.root} did not verify ({len(report.problems)} problems listed "
            f"above). Run 'hint-data get {report.version}' to replace it with a verified copy."
        )


@click.command("get")
@click.argument("version", default=DEFAULT_VERSION)
@click.option("--source", type=click.Choice(SOURCES), default="auto", show_default=True,
              help="auto: verified cache, else download, else regenerate.")
@click.option("--url", default=None, help="Download this archive (http, https or file URL) instead of the mirrors.")
@click.option("--sha256", default=None, help="Expected sha256 of --url (default: the .sha256 file beside it).")
@click.option("--workers", type=click.IntRange(min=1), default=None, help="Worker processes for regeneration.")
@click.option("--progress/--no-progress", default=True, show_default=True, help="Show progress bars.")
@reported
def get_command(version: str, source: str, url: str | None, sha256: str | None, workers: int | None,
                progress: bool) -> None:
    """Make release VERSION available and verified under $HINT_DATA_HOME; print where and how."""
    from hint_data.acquire import obtain

    if sha256 is not None and url is None:
        raise click.UsageError("--sha256 is the digest of --url; pass --url too.")
    if url is not None and source == "regenerate":
        raise click.UsageError("--url downloads; it cannot be combined with --source regenerate.")
    result = obtain(version, source, url, sha256, progress=progress, workers=workers)
    for note in result.notes:
        click.echo(f"note: {note}", err=True)
    click.echo(result.describe())


@click.command("pack")
@click.argument("version")
@click.argument("out_dir", type=click.Path(file_okay=False, path_type=Path))
@click.option("--public", is_flag=True, help="Pack the public export (no test labels) as hint-<V>-public.tar.gz.")
@reported
def pack_command(version: str, out_dir: Path, public: bool) -> None:
    """Write hint-<V>.tar.gz and its .sha256 into OUT_DIR, ready to host."""
    from hint_data.public import pack

    packed = pack(version, out_dir, public=public)
    click.echo(f"Wrote {packed.path} ({_mb(packed.size)}) and {packed.sha256_path}")
    click.echo(f"sha256 {packed.sha256}")


@click.command("export-public")
@click.argument("version")
@click.argument("out", type=click.Path(path_type=Path))
@reported
def export_public_command(version: str, out: Path) -> None:
    """Write the public copy of release VERSION (no test labels or truth) to the new folder OUT."""
    from hint_data.public import export_public

    path = export_public(version, out)
    click.echo(f"Wrote the public export of {version!r} to {path} (labels and ground truth left out).")
