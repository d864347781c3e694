"""Size limits of a predictions file, derived from the size of the submission its release expects.

A file is checked against them before it is read whole (docs/design.md section 12, issue 20): a Parquet
file by its footer (rows, columns, row groups, data bytes), a CSV by its header and its bytes,
which a ``.csv.gz`` gives only as it is decompressed in chunks, stopping at the cap. So a small
upload that inflates to gigabytes, a file with millions of rows or tens of thousands of columns
ends as one problem naming the limit, before it costs memory or time.

The limits depend only on what the public export holds (episodes, frames, noise levels) and the
schema's columns, so they say nothing a team could not read from the export.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from hint_eval.errors import Problem, SubmissionError

ROW_MARGIN = 0.05  # rows beyond a complete submission that still get the row-by-row messages (repeats)
MIN_ROW_SLACK = 1_000
EXTRA_COLUMNS = 10  # a few extra columns get the friendly "drop the column" message, not the limit
BYTES_PER_ROW = 160  # a CSV row of full-precision floats is about 100 bytes (ids are added on top)
HEADER_BYTES = 64 * 1024
ROWS_PER_GROUP = 1_000  # row groups of fewer rows than this are no sensible layout
MIN_ROW_GROUPS = 64


@dataclass(frozen=True)
class SizeLimits:
    """The most a predictions file may hold before it is refused unread.

    ``bytes`` caps the CSV text (decompressed, for ``.csv.gz``) and the data of a Parquet file as
    its footer gives it (uncompressed). ``basis`` says in words where the numbers come from.
    """

    rows: int
    columns: int
    row_groups: int
    bytes: int
    basis: str = "the size limit"
    schema_columns: tuple[str, ...] = ()

    @classmethod
    def expected(cls, episodes: int, rows_per_level: int, levels: int, columns: Sequence[str], id_length: int = 16
                 ) -> SizeLimits:
        """Limits for a test set of ``episodes`` with ``rows_per_level`` frames, at ``levels`` noise levels.

        ``columns`` are the schema's columns; ``id_length`` the longest episode id.
        """
        complete = rows_per_level * levels
        rows = complete + max(int(complete * ROW_MARGIN), MIN_ROW_SLACK)
        basis = (f"a complete submission has {rows_per_level:,} frames ({episodes:,} test episodes) x {levels} "
                 f"noise level(s) = {complete:,} rows")
        return cls(rows=rows, columns=len(columns) + EXTRA_COLUMNS,
                   row_groups=max(MIN_ROW_GROUPS, rows // ROWS_PER_GROUP),
                   bytes=rows * (BYTES_PER_ROW + id_length) + HEADER_BYTES, basis=basis,
                   schema_columns=tuple(columns))

    def error(self, which: str, source: str, found: str) -> SubmissionError:
        """The SubmissionError for crossing limit ``which`` (rows, columns, row_groups or bytes)."""
        expected, fix = _WORDING[which]
        text = expected.format(limit=getattr(self, which), basis=self.basis,
                               columns=", ".join(self.schema_columns) or "its columns")
        rule = f"limit.{which}"
        return SubmissionError(source, [Problem(None, None, text, found, fix, rule)], counts={rule: 1})


_WORDING: dict[str, tuple[str, str]] = {
    "rows": ("at most {limit:,} rows (the row limit; {basis}, and a few more are allowed so that repeats are "
             "reported one by one)",
             "write one row per (episode_id, frame, noise) of the test set and nothing else ('hint-eval describe' "
             "gives the counts; hint_eval.write_submission writes such a file)"),
    "columns": ("at most {limit:,} columns (the column limit; the schema's columns are {columns})",
                "keep only the columns of the schema ('hint-eval describe' lists them)"),
    "row_groups": ("at most {limit:,} Parquet row groups (the row-group limit; {basis})",
                   "write the Parquet file with larger row groups (pyarrow's default does; so does "
                   "hint_eval.write_submission)"),
    "bytes": ("at most {limit:,} bytes of table data (the size limit; {basis})",
              "write one row per test frame and noise level with plain numbers (no padding, no extra text), or "
              "submit Parquet; hint_eval.write_submission writes such a file"),
}
