"""Validate a submission against ``schemas/submission.schema.json`` and a release's test set.

:func:`validate` reads the predictions (checking their size against limits derived from the
release first, :func:`size_limits`) and meta.json, runs the table checks of
:mod:`hint_eval.submission.checks` and returns a :class:`ValidationReport` or raises
SubmissionError with every problem (line, column, expectation, finding, fix). Against a full
release it checks the trigger frames and says which trigger a missing row is; with
``public=True`` (:func:`validate_public`, what the hidden-label board runs) it sees only the
public facts of the release (episode ids, frames, noise levels), needs every frame, and so
reveals nothing that the public export does not show.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc

from hint_data.registry import DEFAULT_VERSION
from hint_eval.errors import Problem
from hint_eval.submission.checks import Collector, Columns, check_table
from hint_eval.submission.limits import SizeLimits
from hint_eval.submission.reading import META_NAME, find_meta, read_meta, read_predictions, row_schema
from hint_eval.submission.testset import TestSet, load_testset, suffix_complete

__all__ = ["DEFAULT_CAP", "Columns", "SizeLimits", "ValidationReport", "check_rows", "size_limits", "validate",
           "validate_public"]

DEFAULT_CAP = 50
_NO_FRAME_LIMIT = 2**31 - 1  # frame bound of the release-free checks


@dataclass
class ValidationReport:
    """What a valid submission holds and which results it can have."""

    source: str
    rows: int
    dataset_version: str
    noise_levels: tuple[float, ...]
    missing_noise_levels: tuple[float, ...]
    mtcp_coverage: dict[float, float]  # noise -> fraction of snapshots with every frame to the episode end
    complete: bool  # every frame of every episode at every offered noise level
    meta: dict[str, Any]
    warnings: list[str] = field(default_factory=list)
    columns: Columns | None = field(default=None, repr=False)
    testset: TestSet | None = field(default=None, repr=False)

    def summary(self) -> str:
        """A few lines for the terminal."""
        levels = ", ".join(f"{s:g}" for s in self.noise_levels)
        lines = [f"{self.source}: valid submission for dataset {self.dataset_version} "
                 f"({self.rows:,} rows; noise {levels})."]
        for s in self.missing_noise_levels:
            lines.append(f"  noise {s:g}: not submitted (reported as missing when scored)")
        for s, share in self.mtcp_coverage.items():
            state = "all frames to the episode end present" if share == 1.0 else f"{share:.0%} of snapshots covered"
            lines.append(f"  noise {s:g}: MTCP {'scorable' if share == 1.0 else 'missing'} ({state})")
        lines.extend(f"  warning: {w}" for w in self.warnings)
        return "\n".join(lines)


def validate(
    predictions: str | Path | pd.DataFrame | pa.Table,
    data: str | Path | TestSet = DEFAULT_VERSION,
    meta: str | Path | dict | None = None,
    cap: int = DEFAULT_CAP,
    *,
    public: bool = False,
    name: str | None = None,
    limits: SizeLimits | None = None,
) -> ValidationReport:
    """Check a submission against the schema and release ``data``; raise SubmissionError listing every problem.

    ``data`` is a dataset version, a release folder, or an already loaded :class:`TestSet`;
    ``meta`` a meta.json path or dict (default: meta.json beside a predictions file, if any);
    ``cap`` how many problems the error lists (all are counted).

    ``public=True`` checks only against what the public export holds (:meth:`TestSet.public_view`):
    every frame of every test episode at each submitted noise level, so no problem, count or
    field depends on labels or triggers, and files are named without their folders. Without it,
    a full release gives the trigger-aware messages that help offline. ``name`` is how messages
    name the predictions file; ``limits`` replaces the size limits derived from the release
    (:func:`size_limits`), which are checked before a file is read whole. The report's
    ``testset`` is ``data`` as given (so a host can score what it validated publicly).
    """
    testset = data if isinstance(data, TestSet) else load_testset(data, public=public)
    checked = testset.public_view() if public else testset
    if public and name is None:
        name = Path(predictions).name if isinstance(predictions, str | Path) else None
    sub = read_predictions(predictions, limits=limits or size_limits(checked), name=name)
    problems = Collector(sub.kind, cap)
    meta_doc = _check_meta(find_meta(predictions, meta), checked, problems, public)
    columns, submitted = check_table(sub, checked, problems)
    problems.raise_if_any(sub.source)
    assert columns is not None  # no problems means every column was readable
    coverage = _mtcp_coverage(columns, checked, submitted)
    missing = tuple(s for s in checked.noise_levels if s not in submitted)
    complete = not missing and columns.code.size == checked.complete_rows * len(checked.noise_levels)
    warnings = []
    if any(share < 1.0 for share in coverage.values()):
        warnings.append("MTCP will be reported as missing where frames from a trigger to its episode's end are absent")
    return ValidationReport(
        source=sub.source, rows=int(columns.code.size), dataset_version=checked.version,
        noise_levels=tuple(submitted), missing_noise_levels=missing, mtcp_coverage=coverage, complete=complete,
        meta=meta_doc, warnings=warnings, columns=columns, testset=testset,
    )


def validate_public(
    predictions: str | Path | pd.DataFrame | pa.Table,
    data: str | Path | TestSet,
    meta: str | Path | dict | None = None,
    cap: int = DEFAULT_CAP,
    *,
    name: str | None = None,
    limits: SizeLimits | None = None,
) -> ValidationReport:
    """The hidden-label board's validation: :func:`validate` with ``public=True``, which it cannot turn off.

    Problems speak only of episode ids, frames, noise levels and columns; ``name`` (default: the
    file's own name) is how they name the upload. ``data`` may be the host's full :class:`TestSet`:
    the checks see only its public view, and the report carries it for scoring.
    """
    return validate(predictions, data, meta, cap, public=True, name=name, limits=limits)


def size_limits(testset: TestSet) -> SizeLimits:
    """The size limits of a submission for ``testset`` (every frame at every offered level, the schema's columns)."""
    longest = max((len(str(e)) for e in testset.episodes), default=16)
    return SizeLimits.expected(testset.n_episodes, testset.complete_rows, len(testset.noise_levels),
                               list(row_schema()["properties"]), id_length=longest)


def _check_meta(source: Path | dict | None, testset: TestSet, problems: Collector, public: bool) -> dict[str, Any]:
    """Read meta.json (if any) into ``problems``; a dataset_version other than the release's is one more."""
    if source is None:
        return {}
    name = META_NAME if public and isinstance(source, Path) else None
    meta_doc, meta_problems = read_meta(source, name=name)
    for problem in meta_problems:
        problems.add_fixed(problem)
    version = meta_doc.get("dataset_version")
    if isinstance(version, str) and version != testset.version:
        problems.add_fixed(Problem(
            None, "meta.json dataset_version", f"'{testset.version}', the dataset version being scored against",
            f"'{version}'", f"score against the version the predictions were made on (--data {version}) "
            "or correct dataset_version in meta.json", "meta.dataset_version",
        ))
    return meta_doc


def check_rows(predictions: str | Path | pd.DataFrame | pa.Table, cap: int = DEFAULT_CAP) -> int:
    """Check the rules that need no release (columns, types, ranges, noise levels, probability sums, unique key).

    Returns the number of rows; raises SubmissionError listing every problem. This is what
    :func:`hint_eval.write_submission` runs before writing.
    """
    sub = read_predictions(predictions)
    problems = Collector(sub.kind, cap)
    columns, _ = check_table(sub, _free_testset(sub.table), problems)
    problems.raise_if_any(sub.source)
    return 0 if columns is None else int(columns.code.size)


def _free_testset(table: pa.Table) -> TestSet:
    """A stand-in test set made from the submission itself: every id is known, no frame limit, nothing required."""
    ids: list[str] = []
    if "episode_id" in table.column_names:
        try:
            column = table.column("episode_id").cast(pa.string())
            ids = sorted(str(i) for i in pc.unique(column.drop_null()).to_pylist())
        except (pa.ArrowException, ValueError, TypeError):
            pass  # the column checks report the damage
    empty = pd.DataFrame({c: pd.Series(dtype=object) for c in
                          ["snapshot_id", "episode_id", "code", "trigger_type", "trigger_value", "frame", "label"]})
    levels = tuple(float(v) for v in row_schema()["properties"]["noise"]["enum"])
    return TestSet(version="(any)", root=Path("."), episodes=np.asarray(ids, dtype=object),
                   frames=np.full(len(ids), _NO_FRAME_LIMIT, np.int64), labels=None, triggers=empty,
                   noise_levels=levels)


def _mtcp_coverage(columns: Columns, testset: TestSet, submitted: tuple[float, ...]) -> dict[float, float]:
    """For each submitted noise level, the share of snapshots whose frames run unbroken to the episode end."""
    out = {}
    for level in submitted:
        j = testset.noise_levels.index(level)
        rows = columns.noise == j
        full = suffix_complete(columns.code[rows], columns.frame[rows], testset.frames)
        trig = testset.triggers
        ok = full[trig["code"].to_numpy(), trig["frame"].to_numpy()]
        out[level] = float(ok.mean()) if ok.size else 1.0
    return out
