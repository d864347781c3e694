"""Deterministic release archives (``hint-<V>.tar.gz`` + ``.sha256``) and safe extraction.

Packing the same release twice gives the same bytes: members are sorted, every member has
mtime 0, uid/gid 0, no user or group names and fixed modes (0644 files, 0755 folders), and the
gzip header carries no file name and mtime 0. Every archive holds one top folder
``hint-<V>/``.

Extraction checks every member before writing anything: only regular files and folders are
admitted, under the one top folder, with no absolute path, no ``..`` and no link or device;
then ``tarfile``'s ``data`` filter extracts them (a second, independent lock).
"""

from __future__ import annotations

import gzip
import tarfile
import zlib
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from hint_data.errors import CorruptFileError, DataError, UnsafeFileError
from schemas.kit.atomic import write_atomically, write_bytes_atomically
from schemas.kit.sha256 import sha256_file

_FILE_MODE = 0o644
_DIR_MODE = 0o755


@dataclass(frozen=True)
class PackedArchive:
    """An archive written by :func:`pack_folder`."""

    path: Path
    sha256_path: Path
    sha256: str
    size: int


def _tarinfo(name: str, path: Path) -> tarfile.TarInfo:
    info = tarfile.TarInfo(name)
    info.mtime = 0
    info.uid = info.gid = 0
    info.uname = info.gname = ""
    if path.is_dir():
        info.type = tarfile.DIRTYPE
        info.mode = _DIR_MODE
    else:
        info.type = tarfile.REGTYPE
        info.mode = _FILE_MODE
        info.size = path.stat().st_size
    return info


def pack_folder(folder: Path, top: str, out_path: Path, *, compresslevel: int = 6) -> PackedArchive:
    """Write ``folder``'s files as ``out_path`` (a .tar.gz with top folder ``top``) and ``out_path.sha256``.

    Both files are written under temporary names and renamed into place.
    """
    folder, out_path = Path(folder), Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    entries = sorted(folder.rglob("*"), key=lambda p: p.relative_to(folder).as_posix())
    for path in entries:
        if path.is_symlink() or not (path.is_file() or path.is_dir()):
            raise UnsafeFileError(f"{path} is a link or special file; a release holds only regular files. "
                                  f"Remove it and run 'hint-data verify {folder}'.")
    digest = ""

    def write_tar(tmp: Path) -> None:
        nonlocal digest
        with open(tmp, "wb") as raw, gzip.GzipFile(
            filename="", mode="wb", fileobj=raw, mtime=0, compresslevel=compresslevel
        ) as gz, tarfile.open(fileobj=gz, mode="w", format=tarfile.PAX_FORMAT) as tar:
            tar.addfile(_tarinfo(top, folder))
            for path in entries:
                name = f"{top}/{path.relative_to(folder).as_posix()}"
                info = _tarinfo(name, path)
                if info.isdir():
                    tar.addfile(info)
                else:
                    with open(path, "rb") as handle:
                        tar.addfile(info, handle)
        digest = sha256_file(tmp)

    write_atomically(out_path, write_tar)
    sha_path = out_path.with_name(out_path.name + ".sha256")
    write_bytes_atomically(sha_path, f"{digest}  {out_path.name}\n")
    return PackedArchive(out_path, sha_path, digest, out_path.stat().st_size)


def _check_member(member: tarfile.TarInfo, top: str, archive: Path) -> None:
    name = member.name
    pure = PurePosixPath(name)

    def refuse(why: str) -> UnsafeFileError:
        return UnsafeFileError(
            f"archive {archive} has a member {name!r} that {why}; a release archive holds only files and folders "
            f"under {top + '/'!r}. Nothing was extracted and the archive should not be trusted: get the release "
            f"from another mirror or regenerate it ('hint-data get <version> --source regenerate')."
        )

    if name.startswith(("/", "\\")) or pure.is_absolute() or (len(name) > 1 and name[1] == ":"):
        raise refuse("is an absolute path")
    if ".." in pure.parts or "\\" in name:
        raise refuse("would land outside the target folder")
    if member.issym() or member.islnk():
        raise refuse(f"is a link to {member.linkname!r}")
    if not (member.isfile() or member.isdir()):
        raise refuse("is a device, pipe or other special file")
    if pure.parts[0] != top:
        raise refuse(f"is outside the top folder {top!r}")


def safe_extract(archive: Path, target: Path, top: str) -> Path:
    """Extract ``archive`` (tar or tar.gz) into the folder ``target``; return ``target / top``.

    Every member is checked first (see the module docstring); an unsafe one raises
    :class:`UnsafeFileError` before anything is written.
    """
    archive, target = Path(archive), Path(target)
    try:
        with tarfile.open(archive, mode="r:*") as tar:
            members = tar.getmembers()
            if not members:
                raise CorruptFileError(f"archive {archive} is empty; expected a folder {top + '/'!r}.")
            for member in members:
                _check_member(member, top, archive)
            target.mkdir(parents=True, exist_ok=True)
            tar.extractall(target, members=members, filter="data")
    except DataError:
        raise
    except tarfile.FilterError as exc:
        raise UnsafeFileError(
            f"archive {archive} has a member that tarfile's data filter refuses ({exc}). Nothing outside {target} "
            f"was written; get the release from another mirror or regenerate it."
        ) from None
    except (tarfile.TarError, EOFError, zlib.error, gzip.BadGzipFile) as exc:
        raise CorruptFileError(
            f"{archive} is not a readable .tar.gz archive ({type(exc).__name__}: {exc}). Delete it and download "
            f"it again, or regenerate the release with 'hint-data get <version> --source regenerate'."
        ) from None
    except OSError as exc:
        raise DataError(f"could not extract {archive} into {target}: {exc}. Free some disk space or check "
                        f"permissions, then run the command again.") from None
    root = target / top
    if not root.is_dir():
        raise CorruptFileError(f"archive {archive} has no top folder {top + '/'!r}.")
    return root
