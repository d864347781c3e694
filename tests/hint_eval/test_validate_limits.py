"""Size limits (docs/design.md section 12, issue 20): a file too big for its release is refused before it is read whole.

The attacks of issue 20 at test size: a small Parquet with far more rows than the release has
frames, a gzip CSV that inflates far past any real submission, a CSV that is all columns. Each
is one problem naming the limit, the expected size and the fix, found without reading the
table; and the checks that remain stay linear (a wide table is checked in well under a second).
"""

from __future__ import annotations

import dataclasses
import time
import zlib

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

from hint_eval.errors import SubmissionError
from hint_eval.submission import reading
from hint_eval.submission.testset import load_testset
from hint_eval.submission.validation import check_rows, size_limits, validate, validate_public
from tests.hint_eval.submission_utils import PROBA, predictions


@pytest.fixture(scope="module")
def testset(fake_release):
    return load_testset(fake_release)


@pytest.fixture(scope="module")
def good(testset):
    return predictions(testset, "random")


def _limit_problem(run, which: str):
    with pytest.raises(SubmissionError) as info:
        run()
    [problem] = info.value.problems
    assert problem.rule == f"limit.{which}" and info.value.counts == {f"limit.{which}": 1}
    assert problem.fix and "limit" in problem.expected
    return problem, str(info.value)


def _no_reading(monkeypatch):
    """Make reading a table whole fail the test: the limits must be found before it."""
    def refuse(*_args, **_kwargs):
        raise AssertionError("the table was read whole")

    monkeypatch.setattr(pq.ParquetFile, "read", refuse)
    monkeypatch.setattr(pacsv, "read_csv", refuse)


def test_the_limits_follow_the_release_and_a_complete_submission_fits(testset, good, tmp_path):
    limits = size_limits(testset)
    complete = testset.complete_rows * len(testset.noise_levels)
    assert complete == len(good) and complete < limits.rows <= complete + max(complete // 10, 1000)
    assert limits.columns >= 6 and f"= {complete:,} rows" in limits.basis
    for name in ("p.csv", "p.csv.gz", "p.parquet"):
        path = tmp_path / name
        good.to_parquet(path, index=False) if name.endswith("parquet") else good.to_csv(path, index=False)
        assert validate(path, data=testset).rows == complete, name


def test_a_parquet_with_too_many_rows_is_refused_from_its_footer(testset, tmp_path, monkeypatch):
    rows = 50_000  # a few hundred kB of zstd: far more rows than the release has frames
    table = pa.table({"episode_id": pa.array([testset.episodes[0]] * rows), "frame": np.zeros(rows, np.int64),
                      "noise": np.zeros(rows), **{c: np.full(rows, 1 / 3) for c in PROBA}})
    path = tmp_path / "bomb.parquet"
    pq.write_table(table, path, compression="zstd")
    _no_reading(monkeypatch)
    problem, text = _limit_problem(lambda: validate_public(path, data=testset), "rows")
    limit = size_limits(testset).rows
    assert f"at most {limit:,} rows" in problem.expected and f"{rows:,} rows in the Parquet footer" in problem.found
    assert f"{testset.complete_rows * 3:,} rows" in problem.expected and "one row per" in problem.fix
    assert text.startswith("bomb.parquet is not a valid")


def test_the_row_limit_is_a_parameter(testset, good, tmp_path):
    path = tmp_path / "p.parquet"
    good.to_parquet(path, index=False)
    low = dataclasses.replace(size_limits(testset), rows=1_000)
    problem, _ = _limit_problem(lambda: validate(path, data=testset, limits=low), "rows")
    assert "at most 1,000 rows" in problem.expected and f"{len(good):,} rows" in problem.found


def test_a_parquet_with_tiny_row_groups_or_many_columns_is_refused(testset, good, tmp_path, monkeypatch):
    groups = tmp_path / "groups.parquet"
    pq.write_table(pa.Table.from_pandas(good, preserve_index=False), groups, row_group_size=50)
    wide = tmp_path / "wide.parquet"
    pq.write_table(pa.table({f"c{i}": [0.0] for i in range(40)}), wide)
    _no_reading(monkeypatch)
    problem, _ = _limit_problem(lambda: validate(groups, data=testset), "row_groups")
    assert f"{pq.ParquetFile(groups).metadata.num_row_groups:,} row groups" in problem.found
    assert "row group" in problem.fix
    problem, _ = _limit_problem(lambda: validate(wide, data=testset), "columns")
    assert "40 columns in the Parquet footer" in problem.found and "episode_id, frame, noise" in problem.expected


def test_a_gzip_bomb_is_stopped_at_the_decompressed_cap(testset, tmp_path, monkeypatch):
    limits = size_limits(testset)
    squeeze = zlib.compressobj(9, zlib.DEFLATED, 31)  # gzip framing
    block = b"0," * (1 << 19)
    path = tmp_path / "bomb.csv.gz"
    with path.open("wb") as out:
        for _ in range(20):  # 20 MiB of text in about 20 kB
            out.write(squeeze.compress(block))
        out.write(squeeze.flush())
    assert path.stat().st_size < 100_000
    inflated = []
    real = pa.CompressedInputStream

    class Counting:  # the decompressing stream, counting what it hands out
        def __init__(self, *args, **kwargs):
            self.inner = real(*args, **kwargs)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.inner.close()

        def read_buffer(self, size):
            chunk = self.inner.read_buffer(size)
            inflated.append(chunk.size)
            return chunk

    monkeypatch.setattr(pa, "CompressedInputStream", Counting)
    _no_reading(monkeypatch)
    problem, _ = _limit_problem(lambda: validate_public(path, data=testset), "bytes")
    assert f"at most {limits.bytes:,} bytes" in problem.expected and "decompression stopped" in problem.found
    assert limits.bytes < sum(inflated) <= limits.bytes + reading._CHUNK  # it stopped within a chunk of the cap


def test_a_plain_csv_over_the_cap_or_with_too_many_lines(testset, tmp_path, monkeypatch):
    limits = dataclasses.replace(size_limits(testset), bytes=10_000)
    big = tmp_path / "big.csv"
    big.write_bytes(b"x" * 10_001)
    many = tmp_path / "many.csv"
    many.write_text("episode_id,frame,noise,p_adversarial,p_collaborative,p_neutral\n" + ",,,,,\n" * 20_000)
    _no_reading(monkeypatch)
    problem, _ = _limit_problem(lambda: validate(big, data=testset, limits=limits), "bytes")
    assert "a file of 10,001 bytes" in problem.found
    problem, _ = _limit_problem(lambda: validate(many, data=testset), "rows")
    assert "20,000 lines after the header" in problem.found


def test_a_wide_csv_is_refused_in_well_under_a_second(testset, tmp_path, monkeypatch):
    path = tmp_path / "wide.csv"
    columns = 20_000
    path.write_text(",".join(f"c{i}" for i in range(columns)) + "\n" + ",".join("0" * columns) + "\n")
    _no_reading(monkeypatch)
    start = time.process_time()
    problem, _ = _limit_problem(lambda: validate(path, data=testset), "columns")
    assert time.process_time() - start < 0.5
    assert f"{columns:,} columns in the header line" in problem.found
    assert f"at most {size_limits(testset).columns} columns" in problem.expected


def test_the_column_checks_are_linear_in_the_column_count():
    """Without limits (write_submission's check_rows), 20,000 columns with repeated names: one pass each check."""
    names = [f"c{i % 10_000}" for i in range(20_000)]
    table = pa.Table.from_arrays([pa.array([0.0])] * len(names), names=names)
    start = time.process_time()
    with pytest.raises(SubmissionError) as info:
        check_rows(table)
    assert time.process_time() - start < 1.0  # CPU seconds; a count per name was quadratic: 19 s on this machine
    assert info.value.counts == {"additionalProperties": 20_000, "required": 7}  # 6 missing, 1 repeated
    missing = [p for p in info.value.problems if p.rule == "required" and p.column == "episode_id"]
    assert missing and "and 19,990 more" in missing[0].found  # the column list in a message is capped
    with pytest.raises(SubmissionError) as info:
        check_rows(pa.Table.from_arrays([pa.array([0.0])] * 3, names=["frame", "c0", "frame"]))
    assert [p.found for p in info.value.problems if p.column == "frame" and p.rule == "required"] == [
        "2 columns named 'frame'"]


def test_a_dataframe_over_the_limits_is_refused_before_conversion(testset, good):
    low = dataclasses.replace(size_limits(testset), rows=10)
    problem, _ = _limit_problem(lambda: validate(good, data=testset, limits=low), "rows")
    assert f"{len(good):,} rows in the DataFrame" in problem.found
    wide = pd.DataFrame({f"c{i}": [0.0] for i in range(50)})
    problem, _ = _limit_problem(lambda: validate(wide, data=testset), "columns")
    assert "50 columns in the DataFrame" in problem.found
