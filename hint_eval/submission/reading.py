"""Read a submission: the predictions table (.csv, .csv.gz, .parquet or a DataFrame) and its meta.json.

Reading only turns bytes into a pyarrow table; every rule is checked in :mod:`hint_eval.submission.validation`.
CSV columns that the schema types as strings are read as strings (so an id such as ``0012`` keeps
its zeros), only empty cells count as missing, and ``nan``/``inf`` stay numbers so that the
validator can name them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

import schemas
from hint_eval.errors import Problem, SubmissionError

ROW_SCHEMA = "submission.schema.json"
META_SCHEMA = "submission-meta.schema.json"
SUFFIXES = (".csv", ".csv.gz", ".parquet")
META_NAME = "meta.json"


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


def read_predictions(predictions: str | Path | pd.DataFrame | pa.Table) -> SubmissionTable:
    """Read a predictions file or take an in-memory table; raise SubmissionError when it cannot be read."""
    if isinstance(predictions, pa.Table):
        return SubmissionTable(predictions, "the predictions table", "dataframe", None)
    if isinstance(predictions, pd.DataFrame):
        try:
            table = _table_from_frame(predictions)
        except (pa.ArrowException, ValueError, TypeError) as exc:
            raise _file_problem(
                "the predictions DataFrame", "columns pyarrow can convert", f"a column it cannot ({exc})",
                "give every column one plain type (str ids, int frames, float probabilities)",
            ) from None
        return SubmissionTable(table, "the predictions DataFrame", "dataframe", None)
    path = Path(predictions)
    source = str(path)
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
            source, "a file ending in .csv, .csv.gz or .parquet", f"'{path.name}'",
            "save the predictions as CSV (optionally gzipped) or Parquet, e.g. with hint_eval.write_submission",
        )
    try:
        if suffix == ".parquet":
            return SubmissionTable(pq.read_table(path), source, "parquet", path)
        string_columns = {
            name: pa.string() for name, rule in row_schema()["properties"].items() if rule.get("type") == "string"
        }
        convert = pacsv.ConvertOptions(column_types=string_columns, null_values=[""], strings_can_be_null=True)
        table = pacsv.read_csv(path, convert_options=convert)
    except (pa.ArrowException, OSError, EOFError) as exc:
        kind = "Parquet" if suffix == ".parquet" else "CSV"
        raise _file_problem(
            source, f"a readable {kind} file", f"one that is not ({str(exc).splitlines()[0]})",
            f"write the file again as {kind} (hint_eval.write_submission does it)",
        ) from None
    return SubmissionTable(table, source, "csv", path)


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


def read_meta(meta: Path | dict) -> tuple[dict[str, Any], list[Problem]]:
    """Load meta.json (or take a dict) and check it against the meta schema; return it and its problems."""
    if isinstance(meta, dict):
        document: Any = meta
    else:
        if not meta.is_file():
            return {}, [Problem(None, "meta.json", "a meta.json file", f"no file at {meta}",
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
