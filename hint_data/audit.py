"""``hint-data audit``: the shortcut audit of a release (docs/design.md section 11).

This module only reads the release (the training tables, and the test inputs at sigma 0 with
the labels and trigger table, or the validation split) into arrays; the probes, the bootstrap
and the gate live in :mod:`generator.release.audit`, imported lazily, because the release
build runs the same code as its gate before it writes a manifest (the generator may import
nothing of ``hint_data``). So ``hint-data audit --split val`` on a finished release reproduces
the figures its build was gated on.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from hint_data.errors import DataError, LabelsHiddenError
from hint_data.release import LAYOUT, Release, open_release
from hint_data.windows import Episodes, load_split, load_test_inputs
from schemas.kit.atomic import write_bytes_atomically

AUDIT_SPLITS: tuple[str, ...] = ("test", "val")


def _core() -> Any:
    try:
        from generator.errors import GeneratorError
        from generator.release import audit, audit_features
    except ImportError as exc:
        raise DataError(f"the shortcut audit's probes are not available ({exc}). Install the toolkit with its "
                        f"generator and audit extras: pip install 'hint-bench[audit]'.") from None
    return audit, audit_features, GeneratorError


def _as_audit(features: Any, episodes: Episodes, labels: np.ndarray) -> Any:
    assert episodes.lidar is not None and episodes.skeleton is not None
    track = episodes.track_valid if episodes.track_valid is not None else episodes.present
    return features.AuditEpisodes(lidar=episodes.lidar, track_valid=track, skeleton=episodes.skeleton,
                                  present=episodes.present, label=np.asarray(labels, np.int64))


def _test_set(release: Release, features: Any) -> tuple[Any, Any]:
    """The test inputs at sigma 0 with their labels, and the snapshots of ``test/triggers.parquet``."""
    if release.public or not release.path("test_labels").is_file():
        raise LabelsHiddenError(f"release {release.root} is a public export without test labels; the audit scores "
                                f"probes against them. Audit the private release (or pass --split val).")
    episodes = load_test_inputs(release, float(LAYOUT["reference_noise"]))
    labels = release.read_numpy_table("test_labels")
    by_id = dict(zip(labels["episode_id"].astype(str), labels["label"].astype(np.int64), strict=True))
    try:
        y = np.array([by_id[str(e)] for e in episodes.episode_id], np.int64)
    except KeyError as exc:
        raise DataError(f"test episode {exc.args[0]!r} of {release.root} has no label in test/labels.parquet. "
                        f"Run 'hint-data verify {release.root}'.") from None
    triggers = release.read_numpy_table("test_triggers")
    row = {str(e): i for i, e in enumerate(episodes.episode_id)}
    rows = [(row[str(t.episode_id)], str(t.trigger_type), int(t.trigger_value), int(t.frame))
            for t in triggers.itertuples(index=False) if str(t.episode_id) in row]
    return _as_audit(features, episodes, y), features.snapshots_from_rows(rows)


def _split_set(release: Release, split: str, features: Any) -> tuple[Any, Any]:
    episodes = load_split(release, split)
    if episodes.label is None or episodes.n_episodes == 0:
        raise DataError(f"release {release.root} has no {split!r} episodes in train/lidar.parquet; the audit needs "
                        f"the training split to fit its probes and the test or val split to score them.")
    data = _as_audit(features, episodes, episodes.label)
    return data, features.tracked_snapshots(data)


def audit_release(data: str | Path | Release, split: str = "test", resamples: int | None = None,
                  seed: int = 0) -> dict[str, Any]:
    """Run the shortcut audit on release ``data``, scoring on the ``split`` ("test" or "val") snapshots.

    Returns the ``audit.json`` document (with ``version`` and ``release`` added).
    """
    if split not in AUDIT_SPLITS:
        raise DataError(f"--split must be one of {', '.join(AUDIT_SPLITS)}, got {split!r}.")
    audit, features, generator_error = _core()
    release = open_release(data)
    train, train_snaps = _split_set(release, "train", features)
    evaluation, eval_snaps = _test_set(release, features) if split == "test" else _split_set(release, "val", features)
    try:
        result = audit.run_audit(train, train_snaps, evaluation, eval_snaps, split=split,
                                 resamples=audit.RESAMPLES if resamples is None else resamples, seed=seed)
    except generator_error as exc:
        raise DataError(str(exc)) from None
    return {"version": release.version, "release": str(release.root), **result}


def write_audit(result: dict[str, Any], out: str | Path) -> tuple[Path, Path]:
    """Write ``out/audit.json`` and the data-card section ``out/AUDIT.md``; return both paths."""
    audit, _, _ = _core()
    folder = Path(out).expanduser()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        json_path, card_path = folder / "audit.json", folder / "AUDIT.md"
        write_bytes_atomically(json_path, json.dumps(result, indent=2, sort_keys=True) + "\n")
        card = audit.audit_markdown({result["split"]: result}, heading="#")
        write_bytes_atomically(card_path, card)
    except OSError as exc:
        raise DataError(f"cannot write the audit into {folder} ({exc.strerror or exc}). "
                        f"Choose another --out.") from None
    return json_path, card_path
