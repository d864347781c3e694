"""The paper's report of a summary CSV, its metadata and figures filled from the entries that were scored
(``hint-eval report SUMMARY --submissions DIR``).

It lives beside the leaderboard, not in :mod:`hint_eval.report`, because it scores the entries
through :func:`~hint_eval.leaderboard.ranking.build_leaderboard`, and the leaderboard itself
builds on the report (its page carries the report's tables and figures).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from hint_data.registry import DEFAULT_VERSION
from hint_eval.leaderboard.ranking import DEFAULT_BOOTSTRAP, Entry, Leaderboard, build_leaderboard, confusions
from hint_eval.report.build import ReportOutput, as_summary, build_report
from hint_eval.report.ceiling import summary_audit
from hint_eval.report.data import SLICE_TABLE_COLUMNS, Summary
from hint_eval.report.meta import merge_meta, registry_meta


@dataclass
class SummaryReport:
    """What :func:`report_summary` wrote, and the entries of the submissions folder it skipped."""

    output: ReportOutput
    skipped: list[Entry] = field(default_factory=list)


def report_summary(summary: str | Path | pd.DataFrame | Summary, out_dir: str | Path,
                   submissions: str | Path | None = None, data: str | Path = DEFAULT_VERSION,
                   bootstrap: int = DEFAULT_BOOTSTRAP, seed: int = 0, registry: bool = True,
                   progress: Callable[[str], None] | None = None, by: Sequence[str] | None = None,
                   audit: str | Path | None = None) -> SummaryReport:
    """Write the report of ``summary`` into ``out_dir``.

    Table 1's metadata comes from the registered plugins (``registry``) and, with ``submissions``,
    from each entry's meta.json, which wins field by field; the entries are then scored against
    ``data`` (``bootstrap`` resamples, ``seed``) for the confusion matrices of the models in the summary.
    ``by`` names scenario slices: with ``submissions`` the entries are scored with them (the scorer
    holds the private truth); without, they come from the slices file beside the summary CSV.
    The headroom table and the ceiling figure read the audit.json of the summary's release, or ``audit``
    (:func:`hint_eval.report.ceiling.summary_audit`).
    """
    table = as_summary(summary)
    meta = registry_meta(table.models()) if registry else {}
    matrices = None
    skipped: list[Entry] = []
    if submissions is not None:
        board = build_leaderboard(submissions, data=data, bootstrap=bootstrap, seed=seed, progress=progress, by=by)
        meta = merge_meta({s.entry.name: s.meta for s in board.standings}, meta)
        matrices = {k: v for k, v in confusions(board).items() if k in table.models()}
        skipped = list(board.rejected)
        if by:
            table.slices = _entry_slices(board, table.models())
    source = str(summary) if isinstance(summary, str | Path) else None
    written = build_report(table, out_dir, meta=meta, confusions=matrices, source=source, by=by,
                           audit=summary_audit(table, data, audit))
    return SummaryReport(written, skipped)


def _entry_slices(board: Leaderboard, models: Sequence[str]) -> pd.DataFrame:
    """The scored entries' slice tables (those of the summary's models), one table."""
    frames = [s.entry.results.slices for s in board.standings
              if s.entry.name in models and len(getattr(s.entry.results, "slices", ()))]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=SLICE_TABLE_COLUMNS)
