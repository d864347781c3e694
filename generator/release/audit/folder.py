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
from generator.release.audit.features import PROBES, AuditEpisodes, snapshots_from_rows, tracked_snapshots
from generator.release.audit.probes import probe_pool
from generator.release.audit.profile import UNNAMED, AuditWorld
from generator.release.audit.run import GroundTruth, SplitData, run_audits
from generator.release.audit.scoring import RESAMPLES
from generator.release.audit.truth import Simulator, TruthEpisodes, resimulated_truth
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


def read_split(root: Path, split: str, spatial: tuple[int, ...] = UNNAMED.spatial, actions: bool = False
               ) -> SplitData:
    """The ``split`` episodes of ``train/`` (the :func:`audit_sample` of them) and their snapshots by the
    tracked-state trigger rule at the release's ``spatial`` distances; with ``actions`` their recorded actions."""
    where: list[tuple] = [("split", "==", split)]
    chosen, _ = audit_sample(root, split)
    if chosen is not None:
        where.append(("episode_id", "in", chosen))
    extra = ["a1", "a2"] if actions else []
    lidar = _read(root / FILES["train_lidar"], ["episode_id", "frame", "label", *STATE, "track_valid", *extra], where)
    skeleton = _read(root / FILES["train_skeleton"], ["episode_id", "frame", *SKELETON], where)
    if lidar.num_rows == 0:
        raise ReleaseError(f"{root / FILES['train_lidar']} has no {split!r} episodes; the audit needs the training "
                           f"split to fit its probes and the validation or test snapshots to score them.")
    ids, data = _episodes(lidar, skeleton)
    recorded = None
    if actions:
        rows, frames = _rows(lidar, ids)
        recorded = _dense(lidar, extra, ids, rows, frames, data.present.shape[1])
    return SplitData([str(e) for e in ids], data, tracked_snapshots(data, spatial), recorded)


def _rows(table: pa.Table, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(row in ``ids``, frame) of every row of ``table``."""
    position = {e: i for i, e in enumerate(ids)}
    rows = np.fromiter((position[e] for e in table.column("episode_id").to_pylist()), np.int64)
    return rows, table.column("frame").to_numpy().astype(np.int64)


def read_test_truth(root: Path, ids: list[str]) -> TruthEpisodes:
    """Ground truth of the test episodes ``ids`` (in that order) from ``test/truth.parquet``, with the commitment
    frame of a world that has one (3.0)."""
    path = root / FILES["test_truth"]
    names = pq.read_schema(path).names if path.is_file() else []
    if "commit_frame" not in names:
        raise ReleaseError(f"{path} has no commit_frame column; the commitment probe and the latent ceiling need a "
                           f"release of a world with a commitment time (3.0). Regenerate the release.")
    table = _read(path, ["episode_id", "frame", "x_R", "y_R", "yaw_R", "x_H", "y_H", "yaw_H", "commit_frame"],
                  [("episode_id", "in", ids)])
    rows, frames = _rows(table, np.asarray(ids, dtype=object))
    n_frames = int(frames.max()) + 1 if len(frames) else 0
    cols = {c: table.column(c).to_numpy().astype(np.float64) for c in ("x_R", "y_R", "yaw_R", "x_H", "y_H", "yaw_H")}
    xy = np.zeros((len(ids), n_frames, 2))
    yaw = np.zeros((len(ids), n_frames))
    xy[rows, frames, 0], xy[rows, frames, 1], yaw[rows, frames] = cols["x_H"], cols["y_H"], cols["yaw_H"]
    robot = np.zeros((len(ids), 3))
    robot[rows] = np.column_stack([cols["x_R"], cols["y_R"], cols["yaw_R"]])
    commit = np.zeros(len(ids), np.int64)
    commit[rows] = table.column("commit_frame").to_numpy().astype(np.int64)
    return TruthEpisodes(xy=xy, yaw=yaw, robot=robot, commit=commit, label=np.zeros(len(ids), np.int64))


def read_test(root: Path) -> SplitData:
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
    return SplitData([str(e) for e in ids], data, snapshots_from_rows(rows))


def _ground_truth(root: Path, simulator: Simulator | None, unavailable: str, evaluations: dict[str, SplitData],
                  world: AuditWorld) -> GroundTruth:
    """Where each evaluated split's ground truth comes from: the validation split re-simulated (and checked against
    its recorded actions), the test split from its truth table."""
    max_s = world.commitment.max_s if world.commitment is not None else 0.0

    def reader(split: str, data: SplitData) -> Any:
        if split == "test":
            return lambda: _labelled(read_test_truth(root, data.ids), data)
        assert simulator is not None and data.actions is not None
        return lambda: _labelled(resimulated_truth(simulator, data.ids, data.actions, max_s), data)

    readers = ({split: reader(split, data) for split, data in evaluations.items()}
               if simulator is not None and world.commitment is not None else {})
    return GroundTruth(simulator=simulator, readers=readers,
                       unavailable=unavailable or "the release's world cannot be simulated here")


def _labelled(truth: TruthEpisodes, data: SplitData) -> TruthEpisodes:
    return TruthEpisodes(xy=truth.xy, yaw=truth.yaw, robot=truth.robot, commit=truth.commit, label=data.episodes.label)


def audit_folder(root: str | Path, splits: tuple[str, ...] = ("test",), resamples: int = RESAMPLES,
                 seed: int = 0, workers: int | None = None, world: AuditWorld = UNNAMED,
                 probes: tuple[str, ...] = tuple(PROBES), simulator: Simulator | None = None,
                 unavailable: str = "", with_truth: bool = True) -> dict[str, dict[str, Any]]:
    """Audit the release folder ``root``: probes fit on its training split, scored on each of ``splits``.

    ``world``: the audit profile of the release's world (gate limits, trigger cells, cue models);
    ``probes``: the probes on the release's windows to run; ``simulator``: how to simulate the world
    again for the commitment probe and the latent ceiling (None: they are "not applicable", and
    ``unavailable`` says why, unless the world has no commitment time); ``with_truth`` False leaves them
    out (2.0's audit); ``workers`` processes fit the probes (None: one per core).
    """
    root = Path(root)
    splits = tuple(AUDIT_SPLITS.check(splits, ReleaseError))
    needs_truth = with_truth and world.commitment is not None and simulator is not None
    pool = probe_pool(workers)  # its processes import scikit-learn while the tables are read
    try:
        train = read_split(root, "train", world.spatial)
        evaluations = {s: read_test(root) if s == "test" else read_split(root, "val", world.spatial, needs_truth)
                       for s in splits}
        truth = _ground_truth(root, simulator, unavailable, evaluations, world)
        results = run_audits(train, evaluations, world, probes=probes, truth=truth, with_truth=with_truth,
                             resamples=resamples, seed=seed, pool=pool)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    facts = sample_facts(root, splits)
    if facts is not None:  # said in audit.json too, not only in the data card (a whole audit adds nothing)
        for result in results.values():
            result["sample"] = facts
    return results
