"""Read a release folder's tables into the audit's arrays, and audit it.

One reader for both users of the audit: the release build calls :func:`audit_folder` on the
folder it is writing (before the manifest exists), ``hint-data audit`` on a finished release, so
the gate's figures and ``hint-data audit --split val`` are the same computation on the same bytes.
It reads the Parquet files directly with pyarrow (the generator may not import ``hint_data``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

import schemas
from generator.errors import ReleaseError
from generator.release.audit.features import AuditEpisodes, Snapshots, snapshots_from_rows, tracked_snapshots
from generator.release.audit.probes import RESAMPLES, probe_pool, run_audits
from schemas.kit.params import Param, SomeOf

LAYOUT = schemas.layout()
FILES = LAYOUT["files"]
STATE = list(LAYOUT["lidar_state_columns"])
SKELETON = [LAYOUT["skeleton_column_format"].format(i) for i in range(132)]  # the 3 padding zeros say nothing
SPLITS = ("test", "val")
AUDIT_SPLITS = Param("splits", SomeOf(SPLITS), caller="audit_folder",
                    fix="'test' scores the probes on the test snapshots, 'val' on the validation split's.")
MAX_PER_CLASS = 100
"""Episodes per class and split the audit reads at most (2.0's size: 60 training, 20 validation and 100
test episodes per class, so a registered release is audited whole). A larger custom build is audited
on a fixed sample (the first episodes of each class in table order: training episodes by index,
test episodes by opaque id), so the audit's memory does not grow with the release; the data card
says so."""


def _read(path: Path, columns: list[str], filters: list[tuple] | None = None) -> pa.Table:
    if not path.is_file():
        raise ReleaseError(f"{path} is missing; the audit needs the training tables and the test inputs, labels "
                           f"and trigger table of a complete private release.")
    try:
        return pq.read_table(path, columns=columns, filters=filters)
    except (pa.ArrowException, OSError) as exc:
        raise ReleaseError(f"{path} is not a readable release table ({exc}). Regenerate the release.") from None


def _dense(table: pa.Table, columns: list[str], ids: np.ndarray, rows: np.ndarray, frames: np.ndarray,
           n_frames: int) -> np.ndarray:
    out = np.zeros((len(ids), n_frames, len(columns)), np.float32)
    values = np.column_stack([table.column(c).to_numpy(zero_copy_only=False) for c in columns]).astype(np.float32)
    out[rows, frames] = np.nan_to_num(values, nan=0.0, posinf=0.0, neginf=0.0)
    return out


def _episodes(lidar: pa.Table, skeleton: pa.Table, labels: dict[str, int] | None = None
              ) -> tuple[np.ndarray, AuditEpisodes]:
    """Episode ids (first-appearance order) and their dense arrays; labels from the table or ``labels``."""
    eids = np.asarray(lidar.column("episode_id").to_pylist(), dtype=object)
    ids, first, rows = np.unique(eids, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    ids, rows = ids[order], rank[rows]
    frames = lidar.column("frame").to_numpy().astype(np.int64)
    n_frames = int(frames.max()) + 1 if len(frames) else 0
    present = np.zeros((len(ids), n_frames), bool)
    present[rows, frames] = True
    track = np.zeros((len(ids), n_frames), bool)
    track[rows, frames] = lidar.column("track_valid").to_numpy(zero_copy_only=False)
    position = {e: i for i, e in enumerate(ids)}
    s_rows = np.fromiter((position.get(e, -1) for e in skeleton.column("episode_id").to_pylist()), np.int64)
    if (s_rows < 0).any():
        raise ReleaseError("the skeleton table holds episodes that the lidar table lacks; regenerate the release.")
    s_frames = skeleton.column("frame").to_numpy().astype(np.int64)
    if labels is None:
        y = np.zeros(len(ids), np.int64)
        y[rows] = lidar.column("label").to_numpy().astype(np.int64)
    else:
        try:
            y = np.array([labels[str(e)] for e in ids], np.int64)
        except KeyError as exc:
            raise ReleaseError(f"test episode {exc.args[0]!r} has no label in test/labels.parquet; regenerate the "
                               f"release.") from None
    data = AuditEpisodes(lidar=_dense(lidar, STATE, ids, rows, frames, n_frames), track_valid=track,
                         skeleton=_dense(skeleton, SKELETON, ids, s_rows, s_frames, n_frames), present=present,
                         label=y)
    return ids, data


def _first_per_class(ids: list[str], labels: list[int], cap: int) -> list[str] | None:
    """The first ``cap`` ids of each label, in the given order; None when no label has more."""
    taken: dict[int, int] = {}
    chosen = []
    for eid, label in zip(ids, labels, strict=True):
        if taken.get(label, 0) < cap:
            taken[label] = taken.get(label, 0) + 1
            chosen.append(eid)
    return None if len(chosen) == len(ids) else chosen


def audit_sample(root: str | Path, split: str, cap: int | None = None) -> tuple[list[str] | None, int]:
    """The episodes of ``split`` ("train", "val" or "test") the audit reads: (their ids, or None for all of
    them; the number of episodes the split holds). Reads only the id and label columns."""
    root, cap = Path(root), MAX_PER_CLASS if cap is None else cap
    if split == "test":
        table = _read(root / FILES["test_labels"], ["episode_id", "label"])
        ids, labels = table.column("episode_id").to_pylist(), table.column("label").to_pylist()
    else:
        # one row per episode (its first frame), in table order
        table = _read(root / FILES["train_lidar"], ["episode_id", "label"],
                      [("split", "==", split), ("frame", "==", 0)])
        ids, labels = table.column("episode_id").to_pylist(), table.column("label").to_pylist()
    order = sorted(range(len(ids)), key=ids.__getitem__) if split == "test" else range(len(ids))
    return _first_per_class([ids[i] for i in order], [int(labels[i]) for i in order], cap), len(ids)


def sample_facts(root: str | Path, splits: tuple[str, ...]) -> dict[str, Any] | None:
    """How many episodes of each split the audit reads, or None when it reads every episode."""
    counts = {}
    for split in ("train", *splits):
        chosen, total = audit_sample(root, split)
        counts[split] = {"audited": total if chosen is None else len(chosen), "episodes": total}
    if all(c["audited"] == c["episodes"] for c in counts.values()):
        return None
    return {"max_per_class": MAX_PER_CLASS, "rule": "the first episodes of each class: training episodes by index, "
            "test episodes by opaque id", "splits": counts}


def sample_sentence(facts: dict[str, Any] | None) -> str:
    """The data card's sentence on the audit's sample, from :func:`sample_facts` ("" for a whole audit)."""
    if facts is None:
        return ""
    parts = [f"{c['audited']} of the {c['episodes']} {split} episodes" for split, c in facts["splits"].items()
             if c["audited"] < c["episodes"]]
    return (f"\nAudited on a fixed sample of at most {facts['max_per_class']} episodes per class and split (the "
            f"first of each class: training episodes by index, test episodes by opaque id), so the audit's memory "
            f"does not grow with the release: {', '.join(parts)}.\n")


def sample_note(root: str | Path, splits: tuple[str, ...]) -> str:
    """The data card's sentence on the audit's sample of ``root`` ("" when every episode was audited)."""
    return sample_sentence(sample_facts(root, splits))


def read_split(root: Path, split: str) -> tuple[AuditEpisodes, Snapshots]:
    """The ``split`` episodes of ``train/`` (the :func:`audit_sample` of them) and their snapshots by the
    tracked-state trigger rule."""
    where: list[tuple] = [("split", "==", split)]
    chosen, _ = audit_sample(root, split)
    if chosen is not None:
        where.append(("episode_id", "in", chosen))
    lidar = _read(root / FILES["train_lidar"], ["episode_id", "frame", "label", *STATE, "track_valid"], where)
    skeleton = _read(root / FILES["train_skeleton"], ["episode_id", "frame", *SKELETON], where)
    if lidar.num_rows == 0:
        raise ReleaseError(f"{root / FILES['train_lidar']} has no {split!r} episodes; the audit needs the training "
                           f"split to fit its probes and the validation or test snapshots to score them.")
    _, data = _episodes(lidar, skeleton)
    return data, tracked_snapshots(data)


def read_test(root: Path) -> tuple[AuditEpisodes, Snapshots]:
    """The test inputs at the reference noise (the :func:`audit_sample` of them) with their labels, and the
    snapshots of the trigger table."""
    noise = float(LAYOUT["reference_noise"])
    chosen, _ = audit_sample(root, "test")
    where = None if chosen is None else [("episode_id", "in", chosen)]
    lidar = _read(root / FILES["test_lidar"].format(noise=noise), ["episode_id", "frame", *STATE, "track_valid"],
                  where)
    skeleton = _read(root / FILES["test_skeleton"].format(noise=noise), ["episode_id", "frame", *SKELETON], where)
    table = _read(root / FILES["test_labels"], ["episode_id", "label"])
    labels = dict(zip(table.column("episode_id").to_pylist(), table.column("label").to_pylist(), strict=True))
    ids, data = _episodes(lidar, skeleton, labels)
    triggers = _read(root / FILES["test_triggers"], ["episode_id", "trigger_type", "trigger_value", "frame"])
    row = {e: i for i, e in enumerate(ids)}
    rows = [(row[e], kind, int(value), int(frame)) for e, kind, value, frame in zip(
        *(triggers.column(c).to_pylist() for c in ("episode_id", "trigger_type", "trigger_value", "frame")),
        strict=True) if e in row]
    return data, snapshots_from_rows(rows)


def audit_folder(root: str | Path, splits: tuple[str, ...] = ("test",), resamples: int = RESAMPLES,
                 seed: int = 0, workers: int | None = None) -> dict[str, dict[str, Any]]:
    """Audit the release folder ``root``: probes fit on its training split, scored on each of ``splits``;
    ``workers`` processes fit the probes (None: one per core)."""
    root = Path(root)
    splits = tuple(AUDIT_SPLITS.check(splits, ReleaseError))
    pool = probe_pool(workers)  # its processes import scikit-learn while the tables are read
    try:
        train, train_snaps = read_split(root, "train")
        evaluations = {s: read_test(root) if s == "test" else read_split(root, "val") for s in splits}
        results = run_audits(train, train_snaps, evaluations, resamples=resamples, seed=seed, pool=pool)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    facts = sample_facts(root, splits)
    if facts is not None:  # said in audit.json too, not only in the data card (a whole audit adds nothing)
        for result in results.values():
            result["sample"] = facts
    return results
