"""Validate a submission against ``schemas/submission.schema.json`` and a release's test set.

The schema drives every check: the column list (``required``, ``additionalProperties``), each
column's ``type``, ``minimum``, ``maximum``, ``enum`` and ``minLength``, and the table rules of its
``x-hint`` block (unique key, probability sum, episode membership, frame range, coverage). Checks
run over whole columns with pyarrow and numpy, never row by row; every broken rule gives
:class:`~hint_eval.errors.Problem` objects with the CSV line, column, expectation, finding and fix.
A keyword the validator does not implement makes the schema itself an error, so the schema and
the checks cannot drift apart silently.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc

from hint_data.registry import DEFAULT_VERSION
from hint_eval.errors import Problem, SubmissionError
from hint_eval.submission.reading import SubmissionTable, find_meta, read_meta, read_predictions, row_schema
from hint_eval.submission.testset import TestSet, load_testset, suffix_complete

DEFAULT_CAP = 50
SUPPORTED_KEYWORDS = {"type", "minimum", "maximum", "enum", "minLength", "description", "x-fix"}
_NO_FRAME_LIMIT = 2**31 - 1  # frame bound of the release-free checks


@dataclass
class Columns:
    """The checked columns of a valid submission, as numpy arrays (one entry per row)."""

    code: np.ndarray  # int64 episode index into TestSet.episodes
    frame: np.ndarray  # int64
    noise: np.ndarray  # int64 index into TestSet.noise_levels
    proba: np.ndarray  # float64 (N, 3), class order of docs/design.md section 2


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
) -> ValidationReport:
    """Check a submission against the schema and release ``data``; raise SubmissionError listing every problem.

    ``data`` is a dataset version, a release folder, or an already loaded :class:`TestSet`;
    ``meta`` a meta.json path or dict (default: meta.json beside a predictions file, if any);
    ``cap`` how many problems the error lists (all are counted).
    """
    testset = data if isinstance(data, TestSet) else load_testset(data)
    sub = read_predictions(predictions)
    meta_doc: dict[str, Any] = {}
    problems = _Collector(sub.kind, cap)
    meta_source = find_meta(predictions, meta)
    if meta_source is not None:
        meta_doc, meta_problems = read_meta(meta_source)
        for problem in meta_problems:
            problems.add_fixed(problem)
        version = meta_doc.get("dataset_version")
        if isinstance(version, str) and version != testset.version:
            problems.add_fixed(Problem(
                None, "meta.json dataset_version", f"'{testset.version}', the dataset version being scored against",
                f"'{version}'", f"score against the version the predictions were made on (--data {version}) "
                "or correct dataset_version in meta.json", "meta.dataset_version",
            ))
    columns, submitted = _check_table(sub, testset, problems)
    problems.raise_if_any(sub.source)
    assert columns is not None  # no problems means every column was readable
    coverage = _mtcp_coverage(columns, testset, submitted)
    missing = tuple(s for s in testset.noise_levels if s not in submitted)
    complete = not missing and columns.code.size == testset.complete_rows * len(testset.noise_levels)
    warnings = []
    if any(share < 1.0 for share in coverage.values()):
        warnings.append("MTCP will be reported as missing where frames from a trigger to its episode's end are absent")
    return ValidationReport(
        source=sub.source, rows=int(columns.code.size), dataset_version=testset.version,
        noise_levels=tuple(submitted), missing_noise_levels=missing, mtcp_coverage=coverage, complete=complete,
        meta=meta_doc, warnings=warnings, columns=columns, testset=testset,
    )


def check_rows(predictions: str | Path | pd.DataFrame | pa.Table, cap: int = DEFAULT_CAP) -> int:
    """Check the rules that need no release (columns, types, ranges, noise levels, probability sums, unique key).

    Returns the number of rows; raises SubmissionError listing every problem. This is what
    :func:`hint_eval.write_submission` runs before writing.
    """
    sub = read_predictions(predictions)
    problems = _Collector(sub.kind, cap)
    columns, _ = _check_table(sub, _free_testset(sub.table), problems)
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


class _Collector:
    """Gathers problems: a few examples per broken rule, a count of all of them, sorted by line."""

    def __init__(self, kind: str, cap: int) -> None:
        self.kind = kind
        self.cap = cap
        self.fixed: list[Problem] = []
        self.rows: list[tuple[int, int, Problem]] = []
        self.total = 0
        self.counts: dict[str, int] = {}

    def _count(self, rule: str, n: int) -> None:
        self.total += n
        if n:
            self.counts[rule] = self.counts.get(rule, 0) + n

    def add_fixed(self, problem: Problem) -> None:
        self.fixed.append(problem)
        self._count(problem.rule, 1)

    def add_rows(self, mask: np.ndarray, make: Callable[[int], Problem]) -> None:
        """Record every row where ``mask`` is True; build Problems only for the first ``cap`` of them."""
        index = np.flatnonzero(mask)
        examples = [make(int(i)) for i in index[: self.cap]]
        for i, problem in zip(index, examples, strict=False):
            self.rows.append((int(i), len(self.rows), problem))
        if examples:
            self._count(examples[0].rule, index.size)

    def add_missing(self, count: int, examples: list[Problem]) -> None:
        self.fixed.extend(examples[: self.cap])
        self._count("x-hint.coverage", count)

    def line(self, row: int) -> int:
        """The 1-based line of data row ``row`` as a user sees it in the CSV (header = line 1)."""
        return row + 2

    def raise_if_any(self, source: str) -> None:
        if not self.total:
            return
        header = [p for p in self.fixed if p.line == 1]
        rest = [p for p in self.fixed if p.line != 1]
        ordered = header + [p for _, _, p in sorted(self.rows, key=lambda r: (r[0], r[1]))] + rest
        if self.kind != "csv":
            source += " (line numbers count as in a CSV with a header: line 2 is the first row, index 0)"
        raise SubmissionError(source, ordered[: self.cap], total=self.total, cap=self.cap, counts=self.counts)


def expected_phrase(name: str, rule: dict[str, Any]) -> str:
    """A phrase for what column ``name`` must hold, built from its schema rule."""
    kind = rule.get("type")
    if "enum" in rule:
        return "one of " + ", ".join(repr(v) if isinstance(v, str) else f"{v!r}" for v in rule["enum"])
    noun = {"number": "a finite number", "integer": "a whole number", "string": "a non-empty string"}.get(kind, kind)
    lo, hi = rule.get("minimum"), rule.get("maximum")
    if lo is not None and hi is not None:
        return f"{noun} in [{lo}, {hi}]"
    if lo is not None:
        return f"{noun} >= {lo}"
    if hi is not None:
        return f"{noun} <= {hi}"
    return str(noun)


def _shown(array: pa.ChunkedArray, row: int) -> str:
    value = array[row].as_py()
    if value is None:
        return "an empty cell"
    if isinstance(value, str):
        return "an empty string" if value == "" else repr(value)
    return repr(value)


def _check_table(
    sub: SubmissionTable, testset: TestSet, problems: _Collector
) -> tuple[Columns | None, tuple[float, ...]]:
    """Run every rule; return the checked columns (None if any problem) and the noise levels submitted."""
    schema = row_schema()
    props: dict[str, dict[str, Any]] = schema["properties"]
    hint = schema["x-hint"]
    table = sub.table
    header_line = 1 if sub.kind == "csv" else None
    names = table.column_names
    for name in schema["required"]:
        if name not in names:
            problems.add_fixed(Problem(
                header_line, name, f"a column named {name!r} ({props[name]['description']})",
                "no such column" + (f" (columns: {', '.join(names)})" if names else " (the file has no header)"),
                f"add the column {name!r}; the header must be {', '.join(schema['required'])}", "required",
            ))
    if schema.get("additionalProperties") is False:
        for name in names:
            if name not in props:
                problems.add_fixed(Problem(
                    header_line, name, f"only the columns {', '.join(props)}", f"an extra column {name!r}",
                    f"drop the column {name!r} (or rename it if it is one of the required ones)",
                    "additionalProperties",
                ))
    for name in sorted({n for n in names if names.count(n) > 1}):
        problems.add_fixed(Problem(header_line, name, "each column once", f"{names.count(name)} columns named {name!r}",
                                   f"keep one column {name!r}", "required"))
        return None, ()
    if table.num_rows == 0:
        problems.add_fixed(Problem(None, None, "at least one prediction row", "an empty table",
                                   "write one row per test frame ('hint-eval describe' gives the counts)",
                                   "x-hint.coverage"))
        return None, ()

    values: dict[str, np.ndarray] = {}
    ok: dict[str, np.ndarray] = {}
    for name, rule in props.items():
        unknown = set(rule) - SUPPORTED_KEYWORDS
        if unknown:
            raise RuntimeError(f"schemas/submission.schema.json uses keyword(s) {sorted(unknown)} for {name!r} "
                               "that hint_eval.submission.validation does not "
                               "implement; implement them before shipping it")
        if name in names:
            values[name], ok[name] = _check_column(name, rule, table.column(name), testset, problems)

    submitted: tuple[float, ...] = ()
    key_rule = hint["key"]
    code = frame = noise = None
    if all(c in ok for c in key_rule["columns"]):
        ids = table.column("episode_id")
        code = testset.codes(ids)
        frame = values["frame"].astype(np.int64)
        noise = values["noise"].astype(np.int64)
        unknown_id = ok["episode_id"] & (code < 0)
        problems.add_rows(unknown_id, lambda i: Problem(
            problems.line(i), "episode_id",
            f"a test episode of dataset {testset.version} ({testset.n_episodes} episodes)",
            _shown(ids, i) + " (not a test episode)", hint["episode_membership"]["fix"], "x-hint.episode_membership",
        ))
        known = ok["episode_id"] & ~unknown_id
        limit = np.where(known, testset.frames[np.maximum(code, 0)], np.iinfo(np.int64).max)
        beyond = known & ok["frame"] & (frame >= limit)
        problems.add_rows(beyond, lambda i: Problem(
            problems.line(i), "frame",
            f"a frame below {int(limit[i])} (episode {ids[i].as_py()!r} has {int(limit[i])} frames)",
            str(int(frame[i])), hint["frame_range"]["fix"], "x-hint.frame_range",
        ))
        usable = known & ok["frame"] & ~beyond & ok["noise"]
        key = _key(code, frame, noise, testset)
        key = np.where(usable, key, -1 - np.arange(key.size))  # unusable rows never collide
        _check_unique(key, ids, frame, noise, testset, problems, key_rule)
        submitted = tuple(s for j, s in enumerate(testset.noise_levels) if np.any(usable & (noise == j)))
        _check_coverage(key, testset, submitted, problems, hint["coverage"]["fix"])

    rule = hint["probability_sum"]
    proba = None
    if all(c in ok for c in rule["columns"]):
        proba = np.column_stack([values[c] for c in rule["columns"]])
        total = proba.sum(axis=1)
        readable = np.logical_and.reduce([ok[c] for c in rule["columns"]])
        off = readable & (np.abs(total - rule["target"]) > rule["tolerance"])
        problems.add_rows(off, lambda i: Problem(
            problems.line(i), "+".join(rule["columns"]),
            f"probabilities summing to {rule['target']} within {rule['tolerance']}",
            f"a sum of {total[i]:.6g}", rule["fix"], "x-hint.probability_sum",
        ))
    if problems.total or code is None or proba is None:
        return None, submitted
    return Columns(code=code, frame=frame, noise=noise, proba=proba), submitted


def _key(code: np.ndarray, frame: np.ndarray, noise: np.ndarray, testset: TestSet) -> np.ndarray:
    """One int64 per (episode, frame, noise), ordered by episode, then frame, then noise."""
    width = int(testset.frames.max()) + 1 if testset.frames.size else 1
    return (code * width + np.clip(frame, 0, width - 1)) * len(testset.noise_levels) + noise


def _check_unique(key: np.ndarray, ids: pa.ChunkedArray, frame: np.ndarray, noise: np.ndarray, testset: TestSet,
                  problems: _Collector, rule: dict[str, Any]) -> None:
    """Every (episode_id, frame, noise) once; a repeat names the line it repeats."""
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    dup = np.flatnonzero(sorted_key[1:] == sorted_key[:-1]) + 1
    repeat = np.zeros(key.size, bool)
    repeat[order[dup]] = True
    first = {}
    if dup.size:
        shown = np.sort(order[dup])[: problems.cap]
        starts = np.searchsorted(sorted_key, key[shown], side="left")
        first = {int(r): int(order[s]) for r, s in zip(shown, starts, strict=True)}
    problems.add_rows(repeat, lambda i: Problem(
        problems.line(i), ",".join(rule["columns"]), "one row per (episode_id, frame, noise)",
        f"a repeat of line {problems.line(first.get(i, i))} ({ids[i].as_py()!r}, {int(frame[i])}, "
        f"{testset.noise_levels[noise[i]]:g})", rule["fix"], "x-hint.key",
    ))


def _check_column(
    name: str, rule: dict[str, Any], column: pa.ChunkedArray, testset: TestSet, problems: _Collector
) -> tuple[np.ndarray, np.ndarray]:
    """Check one column against its schema rule; return its values (numbers as float64) and the rows that pass."""
    n = len(column)
    kind = rule["type"]
    expected = expected_phrase(name, rule)
    fix = rule.get("x-fix", f"correct the column {name!r}")
    ok = np.ones(n, bool)

    def flag(mask: np.ndarray, keyword: str, found: Callable[[int], str] | None = None) -> None:
        nonlocal ok
        mask = mask & ok
        ok &= ~mask
        show = found or (lambda i: _shown(column, i))
        problems.add_rows(mask, lambda i: Problem(problems.line(i), name, expected, show(i), fix,
                                                   f"properties.{name}.{keyword}"))

    if n and column.null_count == n:  # one problem for an empty column, not one per cell
        problems.add_fixed(Problem(None, name, expected, f"an empty column (all {n:,} cells empty)", fix,
                                   f"properties.{name}.type"))
        return np.zeros(n), np.zeros(n, bool)
    null = column.is_null().to_numpy(zero_copy_only=False) if column.null_count else np.zeros(n, bool)
    flag(null, "type")
    atype = column.type
    if pa.types.is_dictionary(atype):
        column = column.cast(atype.value_type)
        atype = column.type
    if kind == "string":
        if not (pa.types.is_string(atype) or pa.types.is_large_string(atype)):
            problems.add_fixed(Problem(None, name, "a column of strings", f"a column of type {atype}",
                                       f"store {name!r} as text ids, not {atype}", f"properties.{name}.type"))
            return np.zeros(n, object), np.zeros(n, bool)
        if "minLength" in rule:
            short = pc.less(pc.utf8_length(column.fill_null("x")), rule["minLength"]).to_numpy(zero_copy_only=False)
            flag(short, "minLength")
        if "enum" in rule:
            flag(~pc.is_in(column, value_set=pa.array(rule["enum"])).to_numpy(zero_copy_only=False), "enum")
        return np.zeros(0, object), ok  # ids are looked up from the arrow column itself

    if pa.types.is_integer(atype) or pa.types.is_floating(atype):
        numbers = column.cast(pa.float64()).fill_null(0.0).to_numpy()
    elif (pa.types.is_string(atype) or pa.types.is_large_string(atype)) and problems.kind == "parquet":
        # Parquet stores types: numbers written as text are a writer bug, refused as the schema says
        cast = "float" if kind == "number" else "int"
        problems.add_fixed(Problem(None, name, f"a column of numbers ({expected})", f"a column of type {atype} "
                                   f"(numbers stored as text)", f"store {name!r} as numbers, e.g. "
                                   f"df[{name!r}] = df[{name!r}].astype({cast}) before writing the Parquet file, or "
                                   f"write it with hint_eval.write_submission", f"properties.{name}.type"))
        return np.zeros(n), np.zeros(n, bool)
    elif pa.types.is_string(atype) or pa.types.is_large_string(atype):
        text = column.fill_null("0").to_numpy(zero_copy_only=False)
        numbers = pd.to_numeric(pd.Series(text), errors="coerce").to_numpy(np.float64)
        said_nan = np.char.lower(np.char.strip(text.astype(str))) == "nan"
        flag(np.isnan(numbers) & ~said_nan, "type")
        numbers = np.where(np.isnan(numbers) & ~said_nan, 0.0, numbers)
    else:
        problems.add_fixed(Problem(None, name, f"a column of numbers ({expected})", f"a column of type {atype}",
                                   fix, f"properties.{name}.type"))
        return np.zeros(n), np.zeros(n, bool)
    flag(~np.isfinite(numbers), "type")
    safe = np.where(np.isfinite(numbers), numbers, 0.0)
    if kind == "integer":
        flag(safe != np.round(safe), "type")
    if "minimum" in rule:
        flag(safe < rule["minimum"], "minimum")
    if "maximum" in rule:
        flag(safe > rule["maximum"], "maximum")
    if "enum" in rule:
        allowed = np.array(rule["enum"], np.float64)
        tol = float(row_schema()["x-hint"].get("noise_tolerance", 0.0))
        if name == "noise":  # the schema lists every level; a release may offer fewer
            allowed = np.array([s for s in testset.noise_levels if np.any(np.abs(allowed - s) <= tol)], np.float64)
        nearest = np.zeros(n, np.int64)
        best = np.full(n, np.inf)
        for k, level in enumerate(allowed):  # a few levels: one pass each beats an (n, k) matrix
            gap = np.abs(safe - level)
            closer = gap < best
            nearest[closer], best[closer] = k, gap[closer]
        flag(best > tol, "enum")
        if name == "noise":  # index into testset.noise_levels
            index = np.array([testset.noise_levels.index(level) for level in allowed] or [0], np.int64)
            return index[nearest].astype(np.float64), ok
    return safe, ok


def _check_coverage(
    key: np.ndarray, testset: TestSet, submitted: tuple[float, ...], problems: _Collector, fix: str,
) -> None:
    """Every trigger frame (every frame, against a public export) must have a row at every submitted noise level."""
    if testset.every_frame:
        codes = np.repeat(np.arange(testset.n_episodes), testset.frames)
        frames = np.concatenate([np.arange(n) for n in testset.frames]) if testset.n_episodes else codes
        trig = pd.DataFrame({"code": codes, "frame": frames, "episode_id": testset.episodes[codes],
                             "trigger_type": "every", "trigger_value": 0})
    else:
        trig = testset.triggers.drop_duplicates(["code", "frame"])
    if trig.empty or not submitted:
        return
    present = np.sort(key[key >= 0])
    noise_index = np.zeros(len(trig), np.int64)
    missing_examples: list[Problem] = []
    missing_total = 0
    for level in submitted:
        want = _key(trig["code"].to_numpy(), trig["frame"].to_numpy(), noise_index + testset.noise_levels.index(level),
                    testset)
        pos = np.clip(np.searchsorted(present, want), 0, max(present.size - 1, 0))
        absent = np.flatnonzero(present[pos] != want) if present.size else np.arange(want.size)
        missing_total += absent.size
        for k in absent[: max(problems.cap - len(missing_examples), 0)]:
            row = trig.iloc[int(k)]
            missing_examples.append(Problem(
                None, None,
                f"a row for episode {row['episode_id']!r}, frame {int(row['frame'])}, noise {level:g} "
                + ("(a public export needs every frame)" if testset.every_frame else
                   f"(the {row['trigger_type']} {int(row['trigger_value'])} trigger frame)"),
                "no such row", fix, "x-hint.coverage",
            ))
    problems.add_missing(missing_total, missing_examples)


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
