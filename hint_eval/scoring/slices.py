"""Scenario slices (``hint-eval score --by``): accuracy and accuracy AUC per kind of episode or moment.

A slice splits the test snapshots by a fact of the release's private ground truth
(``test/truth.parquet``), after Rasouli and Kotseruba's scenario breakdown of PIE (IV 2024):

* ``commitment``: the tercile of the episode's commitment time (truth column ``commit_frame``,
  recorded by the 3.0 world only);
* ``pause``: whether the person stood still (ground-truth speed below :data:`PAUSE_SPEED` for
  :data:`PAUSE_FRAMES` consecutive frames) inside the model's window ending at the trigger frame;
* ``speed``: the tercile of the episode's walking speed (median ground-truth speed over its
  frames with speed >= :data:`PAUSE_SPEED`);
* ``layout``: the tercile of the robot's displacement from the test set's median robot
  position (x_R, y_R), in releases that draw a layout per episode (3.0).

Terciles split the test episodes at the 1/3 and 2/3 quantiles of the value (numpy's linear
interpolation; a value on an edge goes to the lower tercile). For each level and noise level the
rows are the accuracy of every trigger cell with snapshots in the level, the reference
condition's accuracy (where the level has reference snapshots) and the ``accuracy_auc`` of each
trigger type with snapshots in the level (NaN with fewer than two trigger values), with 95 %
intervals from a bootstrap over the level's episodes (seeded from the seed and
``slice/<by>/<level>``). The truth is private: a slice can only be computed where the scorer holds
the full release, never from a public export.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pyarrow as pa

from hint_data.release import open_release
from hint_eval.errors import ScoringError
from hint_eval.scoring import metrics as M
from hint_eval.scoring.bootstrap import percentile_interval, resample_counts
from hint_eval.submission.testset import LAYOUT, RATE_HZ, REFERENCE_CONDITION, TestSet
from schemas.kit.params import Param, SomeOf

PAUSE_SPEED = 0.2
"""m/s: below it a person stands still (people walk at 0.8-1.6 m/s; a tracked standing person's truth is ~0)."""
PAUSE_FRAMES = 5
"""Consecutive slow frames that make a pause: 0.5 s, the shortest pause the 2.0 and 3.0 worlds draw."""
WINDOW = int(LAYOUT["window"])
"""Frames of the window ending at the trigger frame in which a pause counts ("near the trigger")."""
SLICE_COLUMNS = ("by", "level", "range", "trigger_type", "trigger_value", "noise", "metric", "value", "ci_low",
                 "ci_high", "n", "episodes")
"""Columns of a slice table (``Results.slices``; the written ``<stem>.slices.csv`` adds ``model`` first)."""


@dataclass(frozen=True)
class Levels:
    """How one slice splits the snapshots: each trigger-table row's level (-1: in none) and each level's name
    and range in words."""

    by: str
    of_snapshot: np.ndarray
    names: tuple[str, ...]
    ranges: tuple[str, ...]


@dataclass(frozen=True)
class Slice:
    """A declared slice: the truth columns it reads, what it splits by, and how."""

    name: str
    columns: tuple[str, ...]
    what: str
    split: Callable[[dict[str, np.ndarray], TestSet], Levels]


# ---- the ground truth as dense (episodes, frames) matrices ---------------------------------------------------------
def _truth(testset: TestSet, columns: Sequence[str], by: str) -> dict[str, np.ndarray]:
    """``columns`` of test/truth.parquet as dense ``(episodes, frames)`` float matrices (NaN past an episode's end)."""
    release = open_release(testset.root)
    path = release.path("test_truth")
    if not path.is_file():
        raise ScoringError(
            f"--by {by} needs the release's ground truth (test/truth.parquet), which {testset.root} does not hold: "
            "it is a public export or an incomplete copy. Slices come from the private truth, so score against "
            "the full release (the leaderboard host's private bundle) with --data <full release>.")
    lacking = [c for c in columns if c not in _truth_columns(testset)]
    if lacking:
        raise ScoringError(_lacking(by, lacking, testset))
    if not columns:
        return {}
    table = release.read_arrow("test_truth", columns=["episode_id", "frame", *columns])
    code = testset.codes(table["episode_id"])
    frame = table["frame"].to_numpy().astype(np.int64)
    keep = code >= 0
    return {c: M.dense(code[keep], frame[keep], _floats(table[c])[keep], testset.frames, np.nan) for c in columns}


def _truth_columns(testset: TestSet) -> set[str]:
    """The columns of the release's test/truth.parquet (read from its schema, no rows)."""
    import pyarrow.parquet as pq

    return set(pq.read_schema(open_release(testset.root).path("test_truth")).names)


def _floats(column: pa.ChunkedArray) -> np.ndarray:
    return column.to_numpy().astype(np.float64)


def _lacking(by: str, columns: list[str], testset: TestSet) -> str:
    names = ", ".join(repr(c) for c in columns)
    where = {"commit_frame": "the commitment frame is recorded by the 3.0 world only (a commitment time drawn per "
                             "episode): releases 1.0, 2.0 and mini have none"}
    why = "; ".join(where.get(c, f"{c!r} is one of the truth columns of schemas/layout.json") for c in columns)
    return (f"--by {by} needs the column(s) {names} of test/truth.parquet, and release {testset.version} "
            f"({testset.root}) has none: {why}. Every release can be sliced by pause and speed; for --by {by}, score "
            f"against a release that records {names}.")


def speed(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Ground-truth speed (m/s) at each frame: |p(f) - p(f-1)| x rate; NaN at frame 0 and past the episode end."""
    out = np.full(x.shape, np.nan)
    out[:, 1:] = np.hypot(np.diff(x, axis=1), np.diff(y, axis=1)) * RATE_HZ
    return out


# ---- levels --------------------------------------------------------------------------------------------------------
def terciles(values: np.ndarray) -> tuple[np.ndarray, tuple[float, float]]:
    """Tercile (0, 1, 2) of each value at the 1/3 and 2/3 quantiles of the finite values (-1 where NaN)."""
    finite = np.isfinite(values)
    if not finite.any():
        return np.full(values.shape, -1), (np.nan, np.nan)
    q1, q2 = np.quantile(values[finite], [1 / 3, 2 / 3])
    level = np.searchsorted([q1, q2], values, side="left")
    return np.where(finite, level, -1), (float(q1), float(q2))


def _tercile_levels(by: str, per_episode: np.ndarray, testset: TestSet, names: tuple[str, str, str], unit: str,
                    digits: int) -> Levels:
    level, (q1, q2) = terciles(per_episode)
    fmt = f"{{:.{digits}f}}"
    low, high = fmt.format(q1), fmt.format(q2)
    ranges = (f"<= {low} {unit}", f"{low}-{high} {unit}", f"> {high} {unit}")
    return Levels(by, level[testset.triggers["code"].to_numpy()], names, ranges)


def _commitment(truth: dict[str, np.ndarray], testset: TestSet) -> Levels:
    commit = truth["commit_frame"][:, 0]
    seconds = np.where(commit >= 0, commit / RATE_HZ, np.nan)  # -1: never committed, in no level
    return _tercile_levels("commitment", seconds, testset, ("early", "mid", "late"), "s", 1)


def _pause(truth: dict[str, np.ndarray], testset: TestSet) -> Levels:
    slow = speed(truth["x_H"], truth["y_H"]) < PAUSE_SPEED  # NaN (frame 0, past the end) is not slow
    n_ep, width = slow.shape
    csum = np.zeros((n_ep, width + 1), np.int64)
    np.cumsum(slow, axis=1, out=csum[:, 1:])
    ends = np.zeros((n_ep, width), bool)  # a run of PAUSE_FRAMES slow frames ends at f
    ends[:, PAUSE_FRAMES - 1:] = (csum[:, PAUSE_FRAMES:] - csum[:, :width - PAUSE_FRAMES + 1]) == PAUSE_FRAMES
    ecum = np.zeros((n_ep, width + 1), np.int64)
    np.cumsum(ends, axis=1, out=ecum[:, 1:])
    code, f0 = testset.triggers["code"].to_numpy(), testset.triggers["frame"].to_numpy()
    # the run lies inside the window f0 - WINDOW + 1 .. f0, so it ends at f0 - WINDOW + PAUSE_FRAMES or later
    first_end = np.maximum(f0 - WINDOW + PAUSE_FRAMES, 0)
    paused = ecum[code, f0 + 1] - ecum[code, first_end] > 0
    window = f"{WINDOW / RATE_HZ:g} s"
    return Levels("pause", paused.astype(np.int64), ("walking", "paused"),
                  (f"no pause in the {window} before the trigger",
                   f"below {PAUSE_SPEED:g} m/s for >= {PAUSE_FRAMES / RATE_HZ:g} s in the {window} before the trigger"))


def _speed(truth: dict[str, np.ndarray], testset: TestSet) -> Levels:
    v = speed(truth["x_H"], truth["y_H"])
    moving = np.where(v >= PAUSE_SPEED, v, np.nan)
    has = np.isfinite(moving).any(axis=1)
    walking = np.full(v.shape[0], np.nan)
    walking[has] = np.nanmedian(moving[has], axis=1)  # an episode that never moves is in no level
    return _tercile_levels("speed", walking, testset, ("slow", "mid", "fast"), "m/s", 2)


def _layout(truth: dict[str, np.ndarray], testset: TestSet) -> Levels:
    pose = np.column_stack([truth[c][:, 0] for c in ("x_R", "y_R", "yaw_R")])
    if np.allclose(pose, pose[0]):
        x, y, yaw = pose[0]
        raise ScoringError(
            f"--by layout needs a layout drawn per episode, but every test episode of release {testset.version} "
            f"({testset.root}) has the same robot pose in test/truth.parquet (x_R {x:g}, y_R {y:g}, yaw_R {yaw:.3f}): "
            "releases 1.0, 2.0 and mini have one fixed layout; the 3.0 world draws one per episode. Slice this release "
            "by pause or speed instead, or score against a 3.0 release.")
    offset = np.hypot(*(pose[:, :2] - np.median(pose[:, :2], axis=0)).T)
    return _tercile_levels("layout", offset, testset, ("near", "mid", "far"), "m from the median robot position", 2)


SLICES: dict[str, Slice] = {s.name: s for s in (
    Slice("commitment", ("commit_frame",), "tercile of the episode's commitment time", _commitment),
    Slice("pause", ("x_H", "y_H"), "paused or walking in the window before the trigger", _pause),
    Slice("speed", ("x_H", "y_H"), "tercile of the episode's walking speed", _speed),
    Slice("layout", ("x_R", "y_R", "yaw_R"), "tercile of the robot's displacement from the median layout", _layout),
)}
"""Every slice ``--by`` accepts, by name."""

BY = Param("by", SomeOf(tuple(SLICES)), caller="score", optional=True,
           fix=f"Pass a list of slice names ({', '.join(SLICES)}), or None for no slices.")


def slice_levels(names: Sequence[str], testset: TestSet) -> list[Levels]:
    """The levels of each slice in ``names`` on ``testset``, reading the private truth once (ScoringError for the
    first slice whose columns the release lacks)."""
    specs = [SLICES[name] for name in dict.fromkeys(names)]
    if not specs:
        return []
    _truth(testset, (), specs[0].name)  # the truth file itself, before any column
    present = _truth_columns(testset)
    for spec in specs:
        lacking = [c for c in spec.columns if c not in present]
        if lacking:
            raise ScoringError(_lacking(spec.name, lacking, testset))
    truth = _truth(testset, tuple(dict.fromkeys(c for spec in specs for c in spec.columns)), specs[0].name)
    return [spec.split(truth, testset) for spec in specs]


def levels_for(by: str, testset: TestSet) -> Levels:
    """The levels of slice ``by`` on ``testset`` (reads the private truth; ScoringError where it lacks a column)."""
    return slice_levels([by], testset)[0]


# ---- rows ----------------------------------------------------------------------------------------------------------
def slice_rows(levels: Levels, correct: np.ndarray, testset: TestSet, noise_levels: Sequence[float],
               bootstrap: int, seed: int) -> list[dict[str, Any]]:
    """Rows of one slice (columns :data:`SLICE_COLUMNS`) at every noise level.

    ``correct`` holds the trigger-frame outcome of every snapshot, level after level, in the
    order of the trigger table (the scorer's snapshot table).
    """
    trig = testset.triggers
    ttype, tvalue = trig["trigger_type"].to_numpy(), trig["trigger_value"].to_numpy()
    cells, cell_of = np.unique(np.array([f"{t}/{int(v)}" for t, v in zip(ttype, tvalue, strict=True)]),
                               return_inverse=True)
    reference = np.zeros(len(trig), bool)
    for t, v in REFERENCE_CONDITION:
        reference |= (ttype == t) & (tvalue == v)
    per_level = len(trig)
    rows: list[dict[str, Any]] = []
    for index, (name, words) in enumerate(zip(levels.names, levels.ranges, strict=True)):
        sel = levels.of_snapshot == index
        episodes, local = np.unique(trig["code"].to_numpy()[sel], return_inverse=True)
        counts = resample_counts(episodes.size, bootstrap, seed, f"slice/{levels.by}/{name}")
        for k, noise in enumerate(noise_levels):
            hit = correct[k * per_level:(k + 1) * per_level][sel]
            head = {"by": levels.by, "level": name, "range": words, "noise": noise, "episodes": int(episodes.size)}
            found = _accuracy_rows(local, cell_of[sel], cells, reference[sel], hit, episodes.size, counts)
            curves = M.accuracy_auc_samples(local, ttype[sel], tvalue[sel], hit, episodes.size, counts)
            found += [(trigger_type, np.nan, "accuracy_auc", point, samples, n)
                      for trigger_type, (point, samples, n) in curves.items()
                      if n]  # a level without snapshots of a type has no curve of that type (NaN with one value)
            rows += _rows(head, found, counts.shape[0])
    return rows


_Found = tuple[str, float, str, float, np.ndarray, int]
"""(trigger_type, trigger_value, metric, point, resampled values, n) of one slice row before its interval."""


def _accuracy_rows(local: np.ndarray, cell: np.ndarray, cells: np.ndarray, reference: np.ndarray, hit: np.ndarray,
                   n_episodes: int, counts: np.ndarray) -> list[_Found]:
    """Accuracy of every trigger cell with snapshots in the level, then of the reference condition."""
    width = cells.size + 1  # the last column pools the reference condition's cells
    column = np.concatenate([cell, np.full(int(reference.sum()), cells.size)])
    episode = np.concatenate([local, local[reference]])
    hits = np.concatenate([hit, hit[reference]]).astype(np.float64)
    n = np.bincount(episode * width + column, minlength=n_episodes * width).reshape(n_episodes, width)
    h = np.bincount(episode * width + column, weights=hits, minlength=n_episodes * width).reshape(n_episodes, width)
    with np.errstate(divide="ignore", invalid="ignore"):
        point = h.sum(0) / n.sum(0)
        boot = (counts @ h) / (counts @ n) if counts.shape[0] else np.zeros((0, width))
    rows = []
    for j in np.flatnonzero(n.sum(0) > 0):
        if j == cells.size:
            trigger_type, value = "reference", np.nan
        else:
            trigger_type, raw = str(cells[j]).split("/")
            value = float(raw)
        rows.append((trigger_type, value, "accuracy", float(point[j]), boot[:, j], int(n.sum(0)[j])))
    return rows


def _rows(head: dict[str, Any], found: list[_Found], resamples: int) -> list[dict[str, Any]]:
    """The rows of one level and noise level, their intervals from one percentile call over all of them."""
    if resamples and found:
        low, high = percentile_interval(np.column_stack([np.asarray(f[4], np.float64) for f in found]))
    else:
        low = high = np.full(len(found), np.nan)
    return [{"by": head["by"], "level": head["level"], "range": head["range"], "trigger_type": trigger_type,
             "trigger_value": trigger_value, "noise": head["noise"], "metric": metric, "value": float(value),
             "ci_low": float(lo), "ci_high": float(hi), "n": n, "episodes": head["episodes"]}
            for (trigger_type, trigger_value, metric, value, _, n), lo, hi in zip(found, low, high, strict=True)]
