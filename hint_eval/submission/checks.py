"""The table checks of a submission: small named steps, run in order over whole columns.

:data:`TABLE_CHECKS` lists them (as :mod:`hint_eval.models.checks` lists the model checks); each
reads and fills one :class:`TableState` and reports into a :class:`Collector`. The schema
drives them: the column list (``required``, ``additionalProperties``), each column's ``type``,
``minimum``, ``maximum``, ``enum`` and ``minLength``, and the table rules of its ``x-hint`` block
(unique key, probability sum, episode membership, frame range, coverage). Everything runs over
whole columns with pyarrow and numpy; the only Python loops are over columns, noise levels and
the first ``cap`` examples of a broken rule, so the work stays linear (or n log n, for sorting
the keys) in the size of the table.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc

from hint_eval.errors import Problem, SubmissionError
from hint_eval.submission.reading import SubmissionTable, row_schema
from hint_eval.submission.testset import TestSet

SUPPORTED_KEYWORDS = {"type", "minimum", "maximum", "enum", "minLength", "description", "x-fix"}
PUBLIC_COVERAGE = "public.coverage"  # the rule of every frame, against public facts only
SHOWN_COLUMNS = 10  # column names listed in a "no such column" message


@dataclass
class Columns:
    """The checked columns of a valid submission, as numpy arrays (one entry per row)."""

    code: np.ndarray  # int64 episode index into TestSet.episodes
    frame: np.ndarray  # int64
    noise: np.ndarray  # int64 index into TestSet.noise_levels
    proba: np.ndarray  # float64 (N, 3), class order of docs/design.md section 2


class Collector:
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
        """Record a problem of the whole file or of its header."""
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

    def add_missing(self, count: int, examples: list[Problem], rule: str) -> None:
        """Record ``count`` missing rows under ``rule``, of which ``examples`` are shown."""
        self.fixed.extend(examples[: self.cap])
        self._count(rule, count)

    def line(self, row: int) -> int:
        """The 1-based line of data row ``row`` as a user sees it in the CSV (header = line 1)."""
        return row + 2

    def raise_if_any(self, source: str) -> None:
        """Raise SubmissionError with the problems in file order (header, rows, then whole-file ones)."""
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


@dataclass
class TableState:
    """What the table checks share: the input, and what each step has found for the steps after it."""

    sub: SubmissionTable
    testset: TestSet
    problems: Collector
    schema: dict[str, Any] = field(default_factory=row_schema)
    values: dict[str, np.ndarray] = field(default_factory=dict)  # per checked column: numbers (float64)
    ok: dict[str, np.ndarray] = field(default_factory=dict)  # per checked column: the rows that pass
    code: np.ndarray | None = None  # episode index of each row (-1 unknown); set once the key columns are read
    frame: np.ndarray | None = None
    noise: np.ndarray | None = None
    known: np.ndarray | None = None  # rows whose episode_id is a test episode
    usable: np.ndarray | None = None  # rows whose whole key is valid
    key: np.ndarray | None = None
    submitted: tuple[float, ...] = ()
    proba: np.ndarray | None = None
    stop: bool = False  # set by a step after which the others cannot run

    @property
    def table(self) -> pa.Table:
        return self.sub.table

    @property
    def props(self) -> dict[str, dict[str, Any]]:
        return self.schema["properties"]

    @property
    def hint(self) -> dict[str, Any]:
        return self.schema["x-hint"]

    @property
    def header_line(self) -> int | None:
        return 1 if self.sub.kind == "csv" else None


def check_table(sub: SubmissionTable, testset: TestSet, problems: Collector
                ) -> tuple[Columns | None, tuple[float, ...]]:
    """Run :data:`TABLE_CHECKS`; return the checked columns (None if any problem) and the noise levels submitted."""
    state = TableState(sub, testset, problems)
    for check in TABLE_CHECKS:
        check(state)
        if state.stop:
            return None, ()
    if problems.total or state.code is None or state.proba is None:
        return None, state.submitted
    return Columns(code=state.code, frame=state.frame, noise=state.noise, proba=state.proba), state.submitted


def _names_shown(names: list[str]) -> str:
    shown = ", ".join(names[:SHOWN_COLUMNS])
    return shown + (f" and {len(names) - SHOWN_COLUMNS:,} more" if len(names) > SHOWN_COLUMNS else "")


def check_required_columns(s: TableState) -> None:
    """Each column the schema requires is there (``required``)."""
    names = s.table.column_names
    present = set(names)
    for name in s.schema["required"]:
        if name not in present:
            s.problems.add_fixed(Problem(
                s.header_line, name, f"a column named {name!r} ({s.props[name]['description']})",
                "no such column" + (f" (columns: {_names_shown(names)})" if names else " (the file has no header)"),
                f"add the column {name!r}; the header must be {', '.join(s.schema['required'])}", "required",
            ))


def check_extra_columns(s: TableState) -> None:
    """No column the schema does not declare (``additionalProperties: false``)."""
    if s.schema.get("additionalProperties") is not False:
        return
    for name in s.table.column_names:
        if name not in s.props:
            s.problems.add_fixed(Problem(
                s.header_line, name, f"only the columns {', '.join(s.props)}", f"an extra column {name!r}",
                f"drop the column {name!r} (or rename it if it is one of the required ones)", "additionalProperties",
            ))


def check_duplicate_columns(s: TableState) -> None:
    """Each column once; a repeated name stops the checks (which column would be meant is unknown)."""
    counts = Counter(s.table.column_names)  # one pass: a file with 50,000 columns costs 50,000 steps, not 50,000^2
    repeated = sorted(name for name, n in counts.items() if n > 1)
    if repeated:
        name = repeated[0]
        s.problems.add_fixed(Problem(s.header_line, name, "each column once", f"{counts[name]} columns named {name!r}",
                                     f"keep one column {name!r}", "required"))
        s.stop = True


def check_not_empty(s: TableState) -> None:
    """At least one row."""
    if s.table.num_rows == 0:
        s.problems.add_fixed(Problem(None, None, "at least one prediction row", "an empty table",
                                     "write one row per test frame ('hint-eval describe' gives the counts)",
                                     "x-hint.coverage"))
        s.stop = True


def check_column_rules(s: TableState) -> None:
    """Each present column against its schema rule (``type``, ``minimum``, ``maximum``, ``enum``, ``minLength``)."""
    names = set(s.table.column_names)
    for name, rule in s.props.items():
        unknown = set(rule) - SUPPORTED_KEYWORDS
        if unknown:
            raise RuntimeError(f"schemas/submission.schema.json uses keyword(s) {sorted(unknown)} for {name!r} "
                               "that hint_eval.submission.checks does not implement; implement them before "
                               "shipping it")
        if name in names:
            s.values[name], s.ok[name] = _check_column(name, rule, s.table.column(name), s.testset, s.problems)


def check_episode_membership(s: TableState) -> None:
    """Each episode_id is a test episode (``x-hint.episode_membership``); reads the key columns for the steps after."""
    if not all(c in s.ok for c in s.hint["key"]["columns"]):
        return
    ids = s.table.column("episode_id")
    s.code = s.testset.codes(ids)
    s.frame = s.values["frame"].astype(np.int64)
    s.noise = s.values["noise"].astype(np.int64)
    unknown_id = s.ok["episode_id"] & (s.code < 0)
    rule = s.hint["episode_membership"]
    s.problems.add_rows(unknown_id, lambda i: Problem(
        s.problems.line(i), "episode_id",
        f"a test episode of dataset {s.testset.version} ({s.testset.n_episodes} episodes)",
        _shown(ids, i) + " (not a test episode)", rule["fix"], "x-hint.episode_membership",
    ))
    s.known = s.ok["episode_id"] & ~unknown_id


def check_frame_range(s: TableState) -> None:
    """Each frame is below its episode's frame count (``x-hint.frame_range``)."""
    if s.code is None:
        return
    code, frame, known = s.code, s.frame, s.known
    ids = s.table.column("episode_id")
    limit = np.where(known, s.testset.frames[np.maximum(code, 0)], np.iinfo(np.int64).max)
    beyond = known & s.ok["frame"] & (frame >= limit)
    s.problems.add_rows(beyond, lambda i: Problem(
        s.problems.line(i), "frame",
        f"a frame below {int(limit[i])} (episode {ids[i].as_py()!r} has {int(limit[i])} frames)",
        str(int(frame[i])), s.hint["frame_range"]["fix"], "x-hint.frame_range",
    ))
    s.usable = known & s.ok["frame"] & ~beyond & s.ok["noise"]


def check_unique_key(s: TableState) -> None:
    """Every (episode_id, frame, noise) once (``x-hint.key``); a repeat names the line it repeats."""
    if s.code is None:
        return
    key = _key(s.code, s.frame, s.noise, s.testset)
    s.key = np.where(s.usable, key, -1 - np.arange(key.size))  # unusable rows never collide
    levels = s.testset.noise_levels
    s.submitted = tuple(level for j, level in enumerate(levels) if np.any(s.usable & (s.noise == j)))
    order = np.argsort(s.key, kind="stable")
    sorted_key = s.key[order]
    dup = np.flatnonzero(sorted_key[1:] == sorted_key[:-1]) + 1
    repeat = np.zeros(key.size, bool)
    repeat[order[dup]] = True
    first = {}
    if dup.size:
        shown = np.sort(order[dup])[: s.problems.cap]
        starts = np.searchsorted(sorted_key, s.key[shown], side="left")
        first = {int(r): int(order[k]) for r, k in zip(shown, starts, strict=True)}
    ids, frame, noise, rule, line = s.table.column("episode_id"), s.frame, s.noise, s.hint["key"], s.problems.line
    s.problems.add_rows(repeat, lambda i: Problem(
        line(i), ",".join(rule["columns"]), "one row per (episode_id, frame, noise)",
        f"a repeat of line {line(first.get(i, i))} ({ids[i].as_py()!r}, {int(frame[i])}, {levels[noise[i]]:g})",
        rule["fix"], "x-hint.key",
    ))


def check_coverage(s: TableState) -> None:
    """The required rows are there at every submitted noise level (``x-hint.coverage``).

    Against a full release they are the trigger frames; against public facts only (a public
    export or :meth:`TestSet.public_view`) every frame of every episode, named without any word
    of triggers.
    """
    if s.key is None or not s.submitted:
        return
    testset = s.testset
    if testset.every_frame:
        codes = np.repeat(np.arange(testset.n_episodes), testset.frames)
        starts = np.repeat(np.cumsum(testset.frames) - testset.frames, testset.frames)
        frames = np.arange(codes.size) - starts

        def why(_k: int) -> str:
            return "a public export needs every frame of every test episode at each noise level submitted"

        rule = PUBLIC_COVERAGE
        fix = (f"predict every frame of every test episode at each noise level you submit ({testset.n_episodes} "
               f"episodes, {testset.complete_rows:,} rows per noise level; 'hint-eval describe' gives the counts), "
               "or leave that noise level out as a whole")
    else:
        trig = testset.triggers.drop_duplicates(["code", "frame"])
        codes, frames = trig["code"].to_numpy(), trig["frame"].to_numpy()
        kinds, values = trig["trigger_type"].to_numpy(), trig["trigger_value"].to_numpy()

        def why(k: int) -> str:
            return f"the {kinds[k]} {int(values[k])} trigger frame"

        rule, fix = "x-hint.coverage", s.hint["coverage"]["fix"]
    if codes.size == 0:
        return
    present = np.sort(s.key[s.key >= 0])
    examples: list[Problem] = []
    total = 0
    for level in s.submitted:
        want = _key(codes, frames, np.full(codes.size, testset.noise_levels.index(level)), testset)
        pos = np.clip(np.searchsorted(present, want), 0, max(present.size - 1, 0))
        absent = np.flatnonzero(present[pos] != want) if present.size else np.arange(want.size)
        total += absent.size
        for k in absent[: max(s.problems.cap - len(examples), 0)]:
            examples.append(Problem(
                None, None, f"a row for episode {testset.episodes[codes[k]]!r}, frame {int(frames[k])}, "
                f"noise {level:g} ({why(int(k))})", "no such row", fix, rule,
            ))
    s.problems.add_missing(total, examples, rule)


def check_probability_sum(s: TableState) -> None:
    """The three probabilities of each row sum to 1 within the tolerance (``x-hint.probability_sum``)."""
    rule = s.hint["probability_sum"]
    if not all(c in s.ok for c in rule["columns"]):
        return
    s.proba = np.column_stack([s.values[c] for c in rule["columns"]])
    total = s.proba.sum(axis=1)
    readable = np.logical_and.reduce([s.ok[c] for c in rule["columns"]])
    off = readable & (np.abs(total - rule["target"]) > rule["tolerance"])
    s.problems.add_rows(off, lambda i: Problem(
        s.problems.line(i), "+".join(rule["columns"]),
        f"probabilities summing to {rule['target']} within {rule['tolerance']}",
        f"a sum of {total[i]:.6g}", rule["fix"], "x-hint.probability_sum",
    ))


TABLE_CHECKS: tuple[Callable[[TableState], None], ...] = (
    check_required_columns,
    check_extra_columns,
    check_duplicate_columns,
    check_not_empty,
    check_column_rules,
    check_episode_membership,
    check_frame_range,
    check_unique_key,
    check_coverage,
    check_probability_sum,
)
"""The table checks in the order they run (and report: header, rows, then the file's missing rows)."""


def _key(code: np.ndarray, frame: np.ndarray, noise: np.ndarray, testset: TestSet) -> np.ndarray:
    """One int64 per (episode, frame, noise), ordered by episode, then frame, then noise."""
    width = int(testset.frames.max()) + 1 if testset.frames.size else 1
    return (code * width + np.clip(frame, 0, width - 1)) * len(testset.noise_levels) + noise


def _shown(array: pa.ChunkedArray, row: int) -> str:
    value = array[row].as_py()
    if value is None:
        return "an empty cell"
    if isinstance(value, str):
        return "an empty string" if value == "" else repr(value)
    return repr(value)


class _ColumnFlags:
    """The rows of one column that still pass; each broken keyword flags the rows it catches, once."""

    def __init__(self, name: str, rule: dict[str, Any], column: pa.ChunkedArray, problems: Collector) -> None:
        self.name, self.column, self.problems = name, column, problems
        self.expected = expected_phrase(name, rule)
        self.fix = rule.get("x-fix", f"correct the column {name!r}")
        self.ok = np.ones(len(column), bool)

    def flag(self, mask: np.ndarray, keyword: str, found: Callable[[int], str] | None = None) -> None:
        mask = mask & self.ok
        self.ok &= ~mask
        show = found or (lambda i: _shown(self.column, i))
        self.problems.add_rows(mask, lambda i: Problem(self.problems.line(i), self.name, self.expected, show(i),
                                                       self.fix, f"properties.{self.name}.{keyword}"))

    def refuse(self, expected: str, found: str, fix: str | None = None) -> np.ndarray:
        """One problem for the whole column; no row passes."""
        self.problems.add_fixed(Problem(None, self.name, expected, found, fix or self.fix,
                                        f"properties.{self.name}.type"))
        return np.zeros(len(self.column), bool)


def _check_column(
    name: str, rule: dict[str, Any], column: pa.ChunkedArray, testset: TestSet, problems: Collector
) -> tuple[np.ndarray, np.ndarray]:
    """Check one column against its schema rule; return its values (numbers as float64) and the rows that pass."""
    n = len(column)
    flags = _ColumnFlags(name, rule, column, problems)
    if n and column.null_count == n:  # one problem for an empty column, not one per cell
        return np.zeros(n), flags.refuse(flags.expected, f"an empty column (all {n:,} cells empty)")
    null = column.is_null().to_numpy(zero_copy_only=False) if column.null_count else np.zeros(n, bool)
    flags.flag(null, "type")
    if pa.types.is_dictionary(column.type):
        column = flags.column = column.cast(column.type.value_type)
    if rule["type"] == "string":
        return np.zeros(0, object), _string_rules(flags, rule)  # ids are looked up from the arrow column itself
    numbers = _numbers(flags, rule)
    if numbers is None:
        return np.zeros(n), np.zeros(n, bool)
    return _number_rules(flags, rule, numbers, testset), flags.ok


def _is_text(atype: pa.DataType) -> bool:
    return pa.types.is_string(atype) or pa.types.is_large_string(atype)


def _string_rules(flags: _ColumnFlags, rule: dict[str, Any]) -> np.ndarray:
    column, name = flags.column, flags.name
    if not _is_text(column.type):
        return flags.refuse("a column of strings", f"a column of type {column.type}",
                            f"store {name!r} as text ids, not {column.type}")
    if "minLength" in rule:
        short = pc.less(pc.utf8_length(column.fill_null("x")), rule["minLength"]).to_numpy(zero_copy_only=False)
        flags.flag(short, "minLength")
    if "enum" in rule:
        flags.flag(~pc.is_in(column, value_set=pa.array(rule["enum"])).to_numpy(zero_copy_only=False), "enum")
    return flags.ok


def _numbers(flags: _ColumnFlags, rule: dict[str, Any]) -> np.ndarray | None:
    """The column as float64 (bad text flagged and read as 0), or None when the whole column is refused."""
    column, name, atype = flags.column, flags.name, flags.column.type
    if pa.types.is_integer(atype) or pa.types.is_floating(atype):
        return column.cast(pa.float64()).fill_null(0.0).to_numpy()
    if _is_text(atype) and flags.problems.kind == "parquet":
        # Parquet stores types: numbers written as text are a writer bug, refused as the schema says
        cast = "float" if rule["type"] == "number" else "int"
        flags.refuse(f"a column of numbers ({flags.expected})", f"a column of type {atype} (numbers stored as text)",
                     f"store {name!r} as numbers, e.g. df[{name!r}] = df[{name!r}].astype({cast}) before writing the "
                     "Parquet file, or write it with hint_eval.write_submission")
        return None
    if _is_text(atype):
        text = column.fill_null("0").to_numpy(zero_copy_only=False)
        numbers = pd.to_numeric(pd.Series(text), errors="coerce").to_numpy(np.float64)
        said_nan = np.char.lower(np.char.strip(text.astype(str))) == "nan"
        flags.flag(np.isnan(numbers) & ~said_nan, "type")
        return np.where(np.isnan(numbers) & ~said_nan, 0.0, numbers)
    flags.refuse(f"a column of numbers ({flags.expected})", f"a column of type {atype}")
    return None


def _number_rules(flags: _ColumnFlags, rule: dict[str, Any], numbers: np.ndarray, testset: TestSet) -> np.ndarray:
    """Flag non-finite, fractional (integers), out-of-range and non-enum values; return the values to use."""
    flags.flag(~np.isfinite(numbers), "type")
    safe = np.where(np.isfinite(numbers), numbers, 0.0)
    if rule["type"] == "integer":
        flags.flag(safe != np.round(safe), "type")
    if "minimum" in rule:
        flags.flag(safe < rule["minimum"], "minimum")
    if "maximum" in rule:
        flags.flag(safe > rule["maximum"], "maximum")
    if "enum" not in rule:
        return safe
    allowed = np.array(rule["enum"], np.float64)
    tol = float(row_schema()["x-hint"].get("noise_tolerance", 0.0))
    is_noise = flags.name == "noise"
    if is_noise:  # the schema lists every level; a release may offer fewer
        allowed = np.array([s for s in testset.noise_levels if np.any(np.abs(allowed - s) <= tol)], np.float64)
    nearest = np.zeros(safe.size, np.int64)
    best = np.full(safe.size, np.inf)
    for k, level in enumerate(allowed):  # a few levels: one pass each beats an (n, k) matrix
        gap = np.abs(safe - level)
        closer = gap < best
        nearest[closer], best[closer] = k, gap[closer]
    flags.flag(best > tol, "enum")
    if is_noise:  # index into testset.noise_levels
        index = np.array([testset.noise_levels.index(level) for level in allowed] or [0], np.int64)
        return index[nearest].astype(np.float64)
    return safe
