"""Write a file through a temporary name and a rename, so a reader never sees half a file.

The one implementation for every package (generator, hint_data, hint_eval, baselines).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path


def _umask() -> int:
    """The process's umask, read without changing it where Linux shows it (else set and restored at once)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def temporary_beside(path: Path) -> Path:
    """An empty temporary file beside ``path`` with the mode ``path`` will have: its current mode if it
    exists, else what a plain ``open`` would give (0o666 less the umask), not mkstemp's private 0o600."""
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    try:
        mode = path.stat().st_mode & 0o7777
    except FileNotFoundError:
        mode = 0o666 & ~_umask()
    os.chmod(name, mode)
    return Path(name)


def write_atomically(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then rename it to ``path``.

    The temporary name keeps ``path``'s suffix (some writers pick the format from it). On any
    failure, Ctrl-C included, the temporary file is removed and ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_beside(path)
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def write_bytes_atomically(path: str | Path, data: bytes | str) -> Path:
    """Write ``data`` (text is UTF-8 encoded) to ``path`` through a temporary name and a rename."""
    payload = data.encode("utf-8") if isinstance(data, str) else data
    return write_atomically(path, lambda tmp: tmp.write_bytes(payload))


def write_files_atomically(files: Mapping[str | Path, bytes | str]) -> list[Path]:
    """Write several files as a set: all of them, or (on any failure) none, old versions kept.

    Every payload goes to a temporary name first (where a full disk or an unwritable folder
    shows up); only then are the temporaries renamed into place. If a rename fails, the files
    already renamed get their previous versions back (or are removed if they were new).
    """
    targets = [Path(p) for p in files]
    payloads = [d.encode("utf-8") if isinstance(d, str) else d for d in files.values()]
    temps: list[Path] = []
    backups: dict[Path, Path | None] = {}
    try:
        for path, payload in zip(targets, payloads, strict=True):
            path.parent.mkdir(parents=True, exist_ok=True)
            temps.append(temporary_beside(path))
            temps[-1].write_bytes(payload)
        for path in targets:  # hard links keep the old versions for a roll-back, at no copying cost
            backups[path] = None
            if path.exists():
                backup = path.with_name(f".{path.name}.{os.getpid()}.bak")
                backup.unlink(missing_ok=True)
                os.link(path, backup)
                backups[path] = backup
        renamed: list[Path] = []
        try:
            for path, tmp in zip(targets, temps, strict=True):
                os.replace(tmp, path)
                renamed.append(path)
        except BaseException:
            for path in renamed:
                old = backups.get(path)
                if old is not None:
                    os.replace(old, path)
                else:
                    path.unlink(missing_ok=True)
            raise
    finally:
        for tmp in temps:
            tmp.unlink(missing_ok=True)
        for backup in backups.values():
            if backup is not None:
                backup.unlink(missing_ok=True)
    return targets
