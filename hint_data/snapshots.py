"""Load trigger snapshots (``.pkl``) without ever running code from a file.

Two locks: the file's sha256 must match the release manifest (so a file swapped in after
release is refused before it is unpickled), and unpickling goes through
:class:`RestrictedUnpickler`, which resolves only the few globals that rebuild numpy arrays
and a handful of inert builtin types. Anything else (``os.system``, ``builtins.eval``,
``subprocess.Popen``, a class of some package) is refused before it is looked up, so a crafted
pickle cannot run a command. The loaded value must then have the shape that
``schemas/snapshot.schema.json`` declares.

How numpy arrays pickle (numpy 2, protocol 5, in-band): a C- or F-contiguous array reduces to
``numpy._core.numeric._frombuffer(buffer, dtype, shape, order)``, the buffer stored as bytes;
other arrays (non-contiguous, object dtype) to ``numpy._core.multiarray._reconstruct(ndarray,
(0,), b'b')`` plus ``__setstate__``; dtypes to ``numpy.dtype(...)`` plus state; numpy scalars to
``numpy._core.multiarray.scalar(dtype, bytes)``. numpy 1.x writes the same under
``numpy.core``. Out-of-band buffers (``buffer_callback``) are not used by releases: such a
pickle is refused because no buffers are supplied.
"""

from __future__ import annotations

import importlib
import io
import pickle
from collections.abc import Iterator
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.compute as pc

import schemas
from hint_data.errors import ChecksumError, CorruptFileError, ReleaseNotFoundError, UnsafeFileError
from hint_data.params import TRIGGER_TYPE, check, check_noise, check_trigger_value
from hint_data.release import LAYOUT, Release, open_release
from schemas.kit.sha256 import sha256_bytes

MANIFEST = LAYOUT["files"]["manifest"]


def _numpy_global(module: str, name: str) -> Any:
    for prefix in ("numpy._core", "numpy.core"):
        try:
            return getattr(importlib.import_module(f"{prefix}.{module}"), name)
        except (ImportError, AttributeError):
            continue
    raise ImportError(f"numpy has no {module}.{name}")  # pragma: no cover - every numpy >= 1.20 has them


def _allowed_globals() -> dict[tuple[str, str], Any]:
    allowed: dict[tuple[str, str], Any] = {
        ("numpy", "ndarray"): np.ndarray,
        ("numpy", "dtype"): np.dtype,
        ("builtins", "set"): set,
        ("builtins", "frozenset"): frozenset,
        ("builtins", "complex"): complex,
        ("builtins", "bytearray"): bytearray,
    }
    for module, name in (("multiarray", "_reconstruct"), ("multiarray", "scalar"), ("numeric", "_frombuffer")):
        obj = _numpy_global(module, name)
        for prefix in ("numpy._core", "numpy.core"):  # files written by numpy 2 or numpy 1
            allowed[(f"{prefix}.{module}", name)] = obj
    return allowed


ALLOWED_GLOBALS: dict[tuple[str, str], Any] = _allowed_globals()


class RestrictedUnpickler(pickle.Unpickler):
    """An unpickler that resolves only :data:`ALLOWED_GLOBALS` (numpy array rebuilding, inert builtins)."""

    source = "<bytes>"

    def find_class(self, module: str, name: str) -> Any:
        try:
            return ALLOWED_GLOBALS[(module, name)]
        except KeyError:
            raise UnsafeFileError(
                f"{self.source} asks the unpickler for {module}.{name}, which a HINT-Bench snapshot never contains "
                f"(snapshots hold only builtins and numpy arrays). It was refused and nothing in it was run. "
                f"Do not use this file; fetch a clean release with 'hint-data get <version> --source regenerate'."
            ) from None


def safe_loads(data: bytes, source: str = "<bytes>") -> Any:
    """Unpickle ``data`` with :class:`RestrictedUnpickler`; ``source`` names the file in messages."""
    unpickler = RestrictedUnpickler(io.BytesIO(data))
    unpickler.source = source
    try:
        return unpickler.load()
    except UnsafeFileError:
        raise
    except Exception as exc:  # truncated or malformed streams raise many types
        raise CorruptFileError(
            f"{source} is not a readable snapshot pickle ({type(exc).__name__}: {exc}). Run 'hint-data verify' on "
            f"its release and 'hint-data get <version>' to replace it."
        ) from None


_TYPES: dict[str | None, tuple[type, ...]] = {
    "string": (str,),
    "integer": (int, np.integer),
    "number": (int, float, np.integer, np.floating),
}


@dataclass(frozen=True)
class _Field:
    key: str
    types: tuple[type, ...] | None  # None: no type rule
    kind: str
    enum: tuple[Any, ...] | None
    dtype: np.dtype | None  # arrays only
    shape: tuple[Any, ...] | None
    fixed: tuple[tuple[int, int], ...] = ()  # (axis, size) of the shape's fixed dimensions


@lru_cache(maxsize=1)
def _snapshot_spec() -> tuple[frozenset[str], frozenset[str], tuple[_Field, ...]]:
    """``schemas/snapshot.schema.json`` compiled once: required keys, allowed keys, per-field checks."""
    schema = schemas.load("snapshot.schema.json")
    arrays = schema["x-array"]
    fields = []
    for key, spec in schema["properties"].items():
        array = arrays.get(key)
        kind = spec.get("type")
        fields.append(_Field(
            key=key, types=_TYPES.get(kind), kind=kind or "one of " + str(spec.get("enum")),
            enum=tuple(spec["enum"]) if "enum" in spec else None,
            dtype=np.dtype(array["dtype"]) if array else None, shape=tuple(array["shape"]) if array else None,
            fixed=tuple((i, n) for i, n in enumerate(array["shape"]) if isinstance(n, int)) if array else (),
        ))
    return frozenset(schema["required"]), frozenset(schema["properties"]), tuple(fields)


def _check_structure(value: Any, source: str) -> dict[str, Any]:
    """Check a loaded snapshot against ``schemas/snapshot.schema.json`` (keys, types, array dtypes/shapes)."""
    required, allowed, fields = _snapshot_spec()

    def bad(what: str) -> CorruptFileError:
        return CorruptFileError(
            f"{source} is not a HINT-Bench snapshot: {what}. Expected the dict of schemas/snapshot.schema.json. "
            f"Fetch a clean release with 'hint-data get <version>'."
        )

    if not isinstance(value, dict):
        raise bad(f"it holds a {type(value).__name__}, not a dict")
    keys = value.keys()
    if not required <= keys:
        raise bad(f"missing keys {sorted(required - keys)}")
    if not keys <= allowed:
        raise bad(f"unexpected keys {sorted(keys - allowed)}")
    window = None
    for field in fields:
        if field.key not in value:
            continue
        item = value[field.key]
        if field.dtype is not None:
            if type(item) is not np.ndarray or item.dtype != field.dtype:
                raise bad(f"{field.key!r} must be a {field.dtype} array, got {type(item).__name__} "
                          f"{getattr(item, 'dtype', '')}")
            shape = field.shape
            if item.ndim != len(shape) or any(item.shape[i] != n for i, n in field.fixed):
                raise bad(f"{field.key!r} must have shape {list(shape)}, got {item.shape}")
            window = item.shape[0] if window is None else window
            if item.shape[0] != window:
                raise bad(f"{field.key!r} has {item.shape[0]} frames while another array has {window}")
            continue
        ok = field.types is None or (isinstance(item, field.types) and not isinstance(item, bool))
        if field.enum is not None and item not in field.enum:
            ok = False
        if not ok:
            raise bad(f"{field.key!r} is {item!r}, expected {field.kind}")
    return value


def decode_snapshot(data: bytes, source: str = "<bytes>") -> dict[str, Any]:
    """Unpickle snapshot bytes safely and check their structure (no checksum check: see :func:`load_snapshot`)."""
    return _check_structure(safe_loads(data, source), source)


def _read(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise ReleaseNotFoundError(
            f"snapshot {path} does not exist. Run 'hint-data verify' on its release to see what is missing and "
            f"'hint-data get <version>' to fetch a complete copy."
        ) from None
    except IsADirectoryError:
        raise CorruptFileError(f"{path} is a folder, expected a snapshot .pkl file.") from None


def _check_digest(data: bytes, expected: str, path: Path, fix: str) -> None:
    found = sha256_bytes(data)
    if found != expected:
        raise ChecksumError(
            f"{path} has sha256 {found} but its manifest says {expected}: the file changed after the release was "
            f"written, so it was not unpickled. {fix}"
        )


@lru_cache(maxsize=8)
def _release_at(root: str, _stamp: tuple[int, int]) -> Release:
    return open_release(Path(root))


def _find_release(path: Path) -> tuple[Release, str]:
    resolved = path.resolve()
    for parent in resolved.parents:
        manifest = parent / MANIFEST
        if manifest.is_file():
            stat = manifest.stat()
            return _release_at(str(parent), (stat.st_mtime_ns, stat.st_size)), resolved.relative_to(parent).as_posix()
    raise UnsafeFileError(
        f"{path} is not inside a release folder (no manifest.json above it), so its sha256 cannot be checked and "
        f"it was not unpickled. Load snapshots from a release made by 'hint-data get', or pass sha256= the "
        f"digest you trust."
    )


def load_snapshot(path: str | Path, *, sha256: str | None = None) -> dict[str, Any]:
    """Load one snapshot ``.pkl`` after checking its sha256 against its release manifest.

    ``sha256`` replaces the manifest look-up for a file outside any release. Returns the dict of
    ``schemas/snapshot.schema.json``: ids, trigger, frame, t, noise, version, label (absent in a
    public export), ``lidar (W, 9)``, ``skeleton (W, 135)``, ``valid (W,)``.

    Example::

        snap = hint_data.load_snapshot(path)
        snap["lidar"].shape  # (30, 9)
    """
    path = Path(path)
    data = _read(path)
    if sha256 is None:
        release, rel = _find_release(path)
        entry = release.file_index.get(rel)
        if entry is None:
            raise UnsafeFileError(
                f"{path} is not listed in {release.root / MANIFEST}, so nothing vouches for it and it was not "
                f"unpickled. Run 'hint-data verify {release.root}' to see every extra file."
            )
        sha256 = entry["sha256"]
        fix = f"Run 'hint-data verify {release.root}' and 'hint-data get <version>' to replace the release."
    else:
        fix = "Check the digest you passed or fetch the file again."
    _check_digest(data, sha256.lower(), path, fix)
    return decode_snapshot(data, str(path))


def iter_snapshots(
    version: str | Path, noise: float = 0.0, trigger_type: str | None = None, trigger_value: int | None = None
) -> Iterator[dict[str, Any]]:
    """Yield the snapshots of one noise level in trigger-index order, each checked and safely loaded.

    ``trigger_type`` (``"spatial"`` or ``"temporal"``) and ``trigger_value`` (metres or seconds)
    narrow the selection; None means all.

    Example::

        for snap in hint_data.iter_snapshots("mini", noise=0.0, trigger_type="spatial", trigger_value=3):
            ...
    """
    level = check_noise(noise, "iter_snapshots")
    check(TRIGGER_TYPE, trigger_type, "iter_snapshots")
    check_trigger_value(trigger_type, trigger_value, "iter_snapshots")
    release = open_release(version)
    index = release.read_arrow("test_triggers", columns=["snapshot_id", "trigger_type", "trigger_value"])
    if trigger_type is not None:
        index = index.filter(pc.equal(index["trigger_type"], trigger_type))
    if trigger_value is not None:
        index = index.filter(pc.equal(index["trigger_value"], trigger_value))
    rows = zip(index["snapshot_id"].to_pylist(), index["trigger_type"].to_pylist(), strict=True)
    return _iterate(release, level, rows)


def _iterate(release: Release, level: float, rows: Iterator[Any]) -> Iterator[dict[str, Any]]:
    fix = f"Run 'hint-data verify {release.root}' and 'hint-data get {release.version}' to replace the release."
    pattern = LAYOUT["files"]["snapshot"]
    index = release.file_index
    for snapshot_id, trigger_type in rows:
        # plain strings, not Path objects: pathlib parsing would cost more than the unpickling
        rel = pattern.format(noise=level, trigger_type=trigger_type, snapshot_id=snapshot_id)
        entry = index.get(rel)
        if entry is None:
            raise ReleaseNotFoundError(
                f"{rel} is listed in test/triggers.parquet but not in the manifest of {release.root}. {fix}"
            )
        path = release.root / rel
        data = _read(path)
        _check_digest(data, entry["sha256"], path, fix)
        yield decode_snapshot(data, str(path))
