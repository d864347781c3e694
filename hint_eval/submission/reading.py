"""Read a submission: the predictions table (.csv, .csv.gz, .parquet or a DataFrame) and its meta.json.

Reading only turns bytes into a pyarrow table; every rule is checked in :mod:`hint_eval.submission.validation`.
CSV columns that the schema types as strings are read as strings (so an id such as ``0012`` keeps
its zeros), only empty cells count as missing, and ``nan``/``inf`` stay numbers so that the
validator can name them.
"""

from __future__ import annotations

import csv
import json
import os
import zlib
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

import schemas
from hint_eval.errors import Problem, SubmissionError
from hint_eval.submission.limits import SizeLimits

ROW_SCHEMA = "submission.schema.json"
META_SCHEMA = "submission-meta.schema.json"
SUFFIXES = (".csv", ".csv.gz", ".parquet")
META_NAME = "meta.json"
_CHUNK = 1 << 20  # bytes decompressed at a time, so a bomb is stopped within a chunk of the cap


@cache
def row_schema() -> dict[str, Any]:
    """The submission row schema (``schemas/submission.schema.json``), checked against JSON Schema 2020-12."""
    return _checked(ROW_SCHEMA)


@cache
def meta_schema() -> dict[str, Any]:
    """The meta.json schema (``schemas/submission-meta.schema.json``), checked against JSON Schema 2020-12."""
    return _checked(META_SCHEMA)


def _checked(name: str) -> dict[str, Any]:
    from jsonschema import Draft202012Validator

    document = schemas.load(name)
    Draft202012Validator.check_schema(document)
    return document


def schema_version() -> str:
    """Version of the submission row schema (its ``x-version``)."""
    return str(row_schema()["x-version"])


@dataclass(frozen=True)
class SubmissionTable:
    """A predictions table as read, with where it came from (for line numbers in messages)."""

    table: pa.Table
    source: str
    kind: str  # "csv", "parquet" or "dataframe"
    path: Path | None


def suffix_of(path: Path) -> str:
    """The submission suffix of ``path`` (``.csv``, ``.csv.gz`` or ``.parquet``), or '' if it has none of them."""
    name = path.name.lower()
    return next((s for s in sorted(SUFFIXES, key=len, reverse=True) if name.endswith(s)), "")


def _file_problem(source: str, expected: str, found: str, fix: str, rule: str = "file") -> SubmissionError:
    return SubmissionError(source, [Problem(None, None, expected, found, fix, rule)])


def read_predictions(
    predictions: str | Path | pd.DataFrame | pa.Table, limits: SizeLimits | None = None, name: str | None = None,
) -> SubmissionTable:
    """Read a predictions file or take an in-memory table; raise SubmissionError when it cannot be read.

    ``limits`` (if given) are checked before a file is read whole: a Parquet file's footer, a CSV's
    size, line count and header (a ``.csv.gz`` is decompressed in chunks and stopped at the cap).
    ``name`` is how messages name the file (default: its path); a server passes the uploaded name.
    """
    if isinstance(predictions, pa.Table | pd.DataFrame):
        return _read_in_memory(predictions, limits, name)
    path = Path(predictions)
    source = name or str(path)
    suffix = suffix_of(path)
    if not path.is_file():
        if path.is_dir():
            raise _file_problem(source, "a predictions file", "a folder",
                                "name the predictions file inside it (e.g. predictions.parquet)")
        if path.exists():
            raise _file_problem(source, "a regular predictions file", "a device or other special file, not a "
                                "regular file", "save the predictions to a .csv or .parquet file and name that")
        raise _file_problem(source, "a predictions file", "no such file", "check the path")
    if not suffix:
        raise _file_problem(
            source, "a file ending in .csv, .csv.gz or .parquet", f"'{name or path.name}'",
            "save the predictions as CSV (optionally gzipped) or Parquet, e.g. with hint_eval.write_submission",
        )
    try:
        if suffix == ".parquet":
            return SubmissionTable(_read_parquet(path, limits, source), source, "parquet", path)
        table = _read_csv(path, suffix, limits, source)
    except (pa.ArrowException, OSError, EOFError, zlib.error) as exc:
        kind = "Parquet" if suffix == ".parquet" else "CSV"
        reason = _without_paths((str(exc).splitlines() or [type(exc).__name__])[0], path, source)
        raise _file_problem(
            source, f"a readable {kind} file", f"one that is not ({reason})",
            f"write the file again as {kind} (hint_eval.write_submission does it)",
        ) from None
    return SubmissionTable(table, source, "csv", path)


def _without_paths(text: str, path: Path, source: str) -> str:
    """``text`` with the file's path shown as ``source`` and its folder left out (a server's paths stay private)."""
    full = path.resolve()
    for where in (str(full), str(path)):
        text = text.replace(where, source)
    return text.replace(f"{full.parent}{os.sep}", "")


def _read_in_memory(predictions: pd.DataFrame | pa.Table, limits: SizeLimits | None, name: str | None
                    ) -> SubmissionTable:
    """Take a pyarrow Table, or convert a DataFrame, and check its shape against ``limits``."""
    if isinstance(predictions, pa.Table):
        table, source = predictions, name or "the predictions table"
    else:
        source = name or "the predictions DataFrame"
        if limits is not None:
            _check_shape(len(predictions), predictions.shape[1], limits, source, "in the DataFrame")
        try:
            table = _table_from_frame(predictions)
        except (pa.ArrowException, ValueError, TypeError) as exc:
            raise _file_problem(
                source, "columns pyarrow can convert", f"a column it cannot ({exc})",
                "give every column one plain type (str ids, int frames, float probabilities)",
            ) from None
    if limits is not None:
        _check_shape(table.num_rows, table.num_columns, limits, source, "in the table")
    return SubmissionTable(table, source, "dataframe", None)


def _check_shape(rows: int, columns: int, limits: SizeLimits, source: str, where: str) -> None:
    if columns > limits.columns:
        raise limits.error("columns", source, f"{columns:,} columns {where}")
    if rows > limits.rows:
        raise limits.error("rows", source, f"{rows:,} rows {where}")


def _read_parquet(path: Path, limits: SizeLimits | None, source: str) -> pa.Table:
    """Read a Parquet file, after checking its footer against ``limits`` (nothing else is read before)."""
    with pq.ParquetFile(path) as handle:
        if limits is not None:
            footer = handle.metadata
            where = "in the Parquet footer (nothing else was read)"
            _check_shape(footer.num_rows, footer.num_columns, limits, source, where)
            if footer.num_row_groups > limits.row_groups:
                raise limits.error("row_groups", source, f"{footer.num_row_groups:,} row groups {where}")
            data = sum(footer.row_group(i).total_byte_size for i in range(footer.num_row_groups))
            if data > limits.bytes:
                raise limits.error("bytes", source, f"{data:,} bytes of uncompressed data {where}")
        return handle.read()


def _read_csv(path: Path, suffix: str, limits: SizeLimits | None, source: str) -> pa.Table:
    """Read a CSV (or gzipped CSV) whose text, line count and header stay within ``limits``."""
    string_columns = {
        name: pa.string() for name, rule in row_schema()["properties"].items() if rule.get("type") == "string"
    }
    convert = pacsv.ConvertOptions(column_types=string_columns, null_values=[""], strings_can_be_null=True)
    if limits is None:
        return pacsv.read_csv(path, convert_options=convert)
    if suffix == ".csv.gz":
        return _parse_csv(pa.py_buffer(_inflate(path, limits, source)), limits, source, convert)
    size = path.stat().st_size
    if size > limits.bytes:
        raise limits.error("bytes", source, f"a file of {size:,} bytes (nothing was read)")
    with pa.memory_map(str(path)) as mapped:  # no copy: the line count and the parser read the same pages
        return _parse_csv(mapped.read_buffer(), limits, source, convert)


def _inflate(path: Path, limits: SizeLimits, source: str) -> bytes:
    """A ``.csv.gz``'s text, decompressed in chunks; past ``limits.bytes`` decompression stops and it raises."""
    parts: list[pa.Buffer] = []
    size = 0
    with pa.CompressedInputStream(pa.OSFile(str(path)), "gzip") as handle:  # several gzip members read as one
        while (chunk := handle.read_buffer(_CHUNK)).size:
            parts.append(chunk)
            size += chunk.size
            if size > limits.bytes:
                raise limits.error("bytes", source, f"more than {limits.bytes:,} bytes of CSV text after "
                                   "decompression (decompression stopped there)")
    return b"".join(parts)


def _parse_csv(text: pa.Buffer, limits: SizeLimits, source: str, convert: pacsv.ConvertOptions) -> pa.Table:
    """Parse CSV ``text`` once its line count and its header's width are within ``limits``."""
    if text.size:
        view = np.frombuffer(text, np.uint8)
        step = 8 * _CHUNK  # count in slices, so the comparison's temporary stays small
        lines = sum(int(np.count_nonzero(view[i:i + step] == 10)) for i in range(0, view.size, step))
        lines += int(view[-1] != 10)  # a last line without its newline
        if lines - 1 > limits.rows:
            raise limits.error("rows", source, f"{lines - 1:,} lines after the header (the table was not parsed)")
        start = memoryview(text)
        end = bytes(start[:1 << 16]).find(b"\n")
        header = bytes(start[:end] if end >= 0 else start).split(b"\n", 1)[0].rstrip(b"\r")
        columns = len(next(csv.reader([header.decode("utf-8", "replace")]), []))
        if columns > limits.columns:
            raise limits.error("columns", source, f"{columns:,} columns in the header line (the table was not "
                               "parsed)")
    return pacsv.read_csv(pa.BufferReader(text), convert_options=convert)


def _table_from_frame(frame: pd.DataFrame) -> pa.Table:
    """Convert a DataFrame; a column of mixed Python objects becomes text so the validator can name the bad cells."""
    try:
        return pa.Table.from_pandas(frame, preserve_index=False)
    except (pa.ArrowException, ValueError, TypeError):
        columns = {}
        for name in frame.columns:
            try:
                columns[str(name)] = pa.array(frame[name], from_pandas=True)
            except (pa.ArrowException, ValueError, TypeError):
                columns[str(name)] = pa.array([None if pd.isna(v) else str(v) for v in frame[name]], pa.string())
        return pa.table(columns)


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def find_meta(predictions: str | Path | pd.DataFrame | pa.Table, meta: str | Path | dict | None) -> Path | dict | None:
    """The meta.json to use: ``meta`` if given, else ``meta.json`` beside a predictions file, else None."""
    if meta is not None:
        return meta if isinstance(meta, dict) else Path(meta)
    if isinstance(predictions, str | Path):
        beside = Path(predictions).parent / META_NAME
        if beside.is_file():
            return beside
    return None


def read_meta(meta: Path | dict, name: str | None = None) -> tuple[dict[str, Any], list[Problem]]:
    """Load meta.json (or take a dict) and check it against the meta schema; return it and its problems.

    ``name`` is how a message names a missing file (default: its path).
    """
    if isinstance(meta, dict):
        document: Any = meta
    else:
        if not meta.is_file():
            return {}, [Problem(None, "meta.json", "a meta.json file", f"no file at {name or meta}",
                                "check the --meta path, or leave --meta out", "meta")]
        try:
            document = json.loads(meta.read_text(encoding="utf-8"), parse_constant=_no_constant)
        except (ValueError, UnicodeDecodeError) as exc:
            return {}, [Problem(None, "meta.json", "a JSON object", f"text that is not JSON ({exc})",
                                "write meta.json as JSON (see schemas/submission-meta.schema.json)", "meta")]
    try:
        json.dumps(document, allow_nan=False)
    except (ValueError, TypeError) as exc:
        return {}, [Problem(None, "meta.json", "plain JSON values (finite numbers, strings, lists, objects)",
                            f"a value JSON cannot hold ({exc})", "replace NaN / infinity and non-JSON objects",
                            "meta")]
    from jsonschema import Draft202012Validator

    validator = Draft202012Validator(meta_schema(), format_checker=Draft202012Validator.FORMAT_CHECKER)
    problems = []
    for error in sorted(validator.iter_errors(document), key=lambda e: list(e.absolute_path)):
        where = ".".join(str(p) for p in error.absolute_path) or "(top level)"
        rule = "meta." + ".".join(str(p) for p in error.absolute_schema_path)
        expected = error.schema.get("description", error.validator) if isinstance(error.schema, dict) else ""
        problems.append(
            Problem(None, f"meta.json {where}", f"{error.validator} {error.validator_value!r} ({expected})",
                    error.message, "correct meta.json to match schemas/submission-meta.schema.json", rule)
        )
    return (document if isinstance(document, dict) else {}), problems
