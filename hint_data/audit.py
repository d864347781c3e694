"""``hint-data audit``: the shortcut audit of a release (docs/design.md section 11).

This module opens and checks the release and writes the results; reading the tables, the
probes, the bootstrap and the gate live in :mod:`generator.release.audit.folder` and
:mod:`generator.release.audit.probes`, imported lazily, because the release build runs the same code
as its gate before it writes a manifest (the generator may import nothing of ``hint_data``;
this is the second lazy ``hint_data -> generator`` path beside regeneration). So
``hint-data audit --split val`` on a finished release reproduces the figures its build was
gated on.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from hint_data.errors import DataError, InvalidParameterError, LabelsHiddenError
from hint_data.release import Release, open_release
from schemas.kit.atomic import write_bytes_atomically
from schemas.kit.params import OneOf, Param

AUDIT_SPLITS: tuple[str, ...] = ("test", "val")
SPLIT = Param("split", OneOf(AUDIT_SPLITS), caller="audit_release",
              fix="'val' audits a public export, which has no test labels.")


def _core() -> Any:
    try:
        from generator.errors import GeneratorError
        from generator.release.audit import folder, probes
    except ImportError as exc:
        raise DataError(f"the shortcut audit's probes are not available ({exc}). Install the toolkit with its "
                        f"generator and audit extras: pip install 'hint-bench[audit]'.") from None
    return probes, folder, GeneratorError


def audit_release(data: str | Path | Release, split: str = "test", resamples: int | None = None,
                  seed: int = 0) -> dict[str, Any]:
    """Run the shortcut audit on release ``data``, scoring on the ``split`` ("test" or "val") snapshots.

    Returns the ``audit.json`` document (with ``version`` and ``release`` added).
    """
    SPLIT.check(split, InvalidParameterError)
    probes, audit_folder, generator_error = _core()
    release = open_release(data)
    if split == "test" and (release.public or not release.path("test_labels").is_file()):
        raise LabelsHiddenError(f"release {release.root} is a public export without test labels; the audit scores "
                                f"its probes against them. Audit the private release, or pass --split val.")
    try:
        result = audit_folder.audit_folder(release.root, (split,), resamples=probes.RESAMPLES if resamples is None
                                           else resamples, seed=seed)[split]
    except generator_error as exc:
        raise DataError(str(exc)) from None
    return {"version": release.version, "release": str(release.root), **result}


def write_audit(result: dict[str, Any], out: str | Path) -> tuple[Path, Path]:
    """Write ``out/audit.json`` and the data-card section ``out/AUDIT.md``; return both paths."""
    probes, audit_folder, _ = _core()
    folder = Path(out).expanduser()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        json_path, card_path = folder / "audit.json", folder / "AUDIT.md"
        write_bytes_atomically(json_path, json.dumps(result, indent=2, sort_keys=True) + "\n")
        card = probes.audit_markdown({result["split"]: result}, heading="#") + audit_folder.sample_sentence(
            result.get("sample"))
        write_bytes_atomically(card_path, card)
    except OSError as exc:
        raise DataError(f"cannot write the audit into {folder} ({exc.strerror or exc}). "
                        f"Choose another --out.") from None
    return json_path, card_path
