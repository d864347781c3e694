"""Write a valid submission file from a model's outputs.

``write_submission`` takes a DataFrame with the six schema columns, or arrays
(``episode_id``, ``frame``, ``noise`` and either the three ``p_*`` columns or ``proba`` of shape
(N, 3)), checks every rule that needs no release (types, ranges, noise levels, probability
sums, unique key), and writes .csv, .csv.gz or .parquet to a temporary name that is renamed
into place. With ``meta`` it also writes ``meta.json`` beside the file, after checking it
against ``schemas/submission-meta.schema.json``.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from hint_eval.errors import Problem, SubmissionError
from hint_eval.submission.reading import META_NAME, read_meta, row_schema, suffix_of
from hint_eval.submission.validation import check_rows
from schemas.kit.atomic import write_atomically

PROBA_COLUMNS = ("p_adversarial", "p_collaborative", "p_neutral")
_CSV_OPTIONS = pacsv.WriteOptions(quoting_style="needed")


def write_submission(
    df_or_arrays: pd.DataFrame | Mapping[str, Any], path: str | Path, meta: dict[str, Any] | None = None,
) -> Path:
    """Write predictions to ``path`` (.csv, .csv.gz or .parquet) and optional ``meta`` to meta.json beside it.

    Raises SubmissionError, writing nothing, when the rows or the meta break the schema.
    """
    path = Path(path)
    suffix = suffix_of(path)
    if not suffix:
        raise SubmissionError(str(path), [Problem(None, None, "a path ending in .csv, .csv.gz or .parquet",
                                                  f"'{path.name}'", "choose one of those suffixes", "file")])
    table = _as_table(df_or_arrays, str(path))
    check_rows(table)
    meta_text = None
    if meta is not None:
        document, problems = read_meta(dict(meta))
        if problems:
            raise SubmissionError(f"meta for {path}", problems)
        meta_text = json.dumps(document, indent=2, sort_keys=True) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomically(path, lambda tmp: _write_table(table, tmp, suffix))
    if meta_text is not None:
        write_atomically(path.parent / META_NAME, lambda tmp: tmp.write_text(meta_text, encoding="utf-8"))
    return path


def _as_table(data: pd.DataFrame | Mapping[str, Any], source: str) -> pa.Table:
    """The predictions as a pyarrow table with the schema's columns, in schema order, with canonical noise values."""
    columns = dict(data.items()) if isinstance(data, Mapping) else {c: data[c] for c in data.columns}
    if "proba" in columns:
        proba = np.asarray(columns.pop("proba"), np.float64)
        if proba.ndim != 2 or proba.shape[1] != len(PROBA_COLUMNS):
            raise SubmissionError(source, [Problem(None, "proba", "an array of shape (N, 3) in the order "
                                                   "adversarial, collaborative, neutral", f"shape {proba.shape}",
                                                   "pass the model's predict_proba output", "file")])
        columns.update({name: proba[:, i] for i, name in enumerate(PROBA_COLUMNS)})
    order = list(row_schema()["properties"])
    out: dict[str, Any] = {}
    for name in order:
        if name in columns:
            out[name] = np.asarray(columns[name])
    out.update({k: np.asarray(v) for k, v in columns.items() if k not in out})  # check_rows names extras
    if "episode_id" in out:
        out["episode_id"] = out["episode_id"].astype(str)
    if "noise" in out and np.issubdtype(out["noise"].dtype, np.number):
        levels = np.array(row_schema()["properties"]["noise"]["enum"], np.float64)
        tol = float(row_schema()["x-hint"].get("noise_tolerance", 0.0))
        noise = out["noise"].astype(np.float64)
        near = np.abs(noise[:, None] - levels[None, :])
        out["noise"] = np.where(near.min(axis=1) <= tol, levels[near.argmin(axis=1)], noise)
    lengths = {len(v) for v in out.values()}
    if len(lengths) > 1:
        raise SubmissionError(source, [Problem(None, None, "columns of equal length",
                                               f"lengths {sorted(lengths)}", "pass one value per row in every column",
                                               "file")])
    try:
        return pa.table(out)
    except (pa.ArrowException, ValueError, TypeError) as exc:
        raise SubmissionError(source, [Problem(None, None, "columns pyarrow can convert", str(exc),
                                               "give each column one plain type", "file")]) from None


def _write_table(table: pa.Table, tmp: Path, suffix: str) -> None:
    if suffix == ".parquet":
        pq.write_table(table, tmp)
    elif suffix == ".csv.gz":
        with pa.CompressedOutputStream(str(tmp), "gzip") as stream:
            pacsv.write_csv(table, stream, _CSV_OPTIONS)
    else:
        pacsv.write_csv(table, tmp, _CSV_OPTIONS)

