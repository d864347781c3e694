"""The paper's report of a summary CSV, its metadata and figures filled from the entries that were scored
(``hint-eval report SUMMARY --submissions DIR``).

It lives beside the leaderboard, not in :mod:`hint_eval.report`, because it scores the entries
through :func:`~hint_eval.leaderboard.ranking.build_leaderboard`, and the leaderboard itself
builds on the report (its page carries the report's tables and figures).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from hint_data.registry import DEFAULT_VERSION
from hint_eval.leaderboard.ranking import DEFAULT_BOOTSTRAP, Entry, build_leaderboard, confusions
from hint_eval.report.build import ReportOutput, as_summary, build_report
from hint_eval.report.data import Summary
from hint_eval.report.meta import merge_meta, registry_meta


@dataclass
class SummaryReport:
    """What :func:`report_summary` wrote, and the entries of the submissions folder it skipped."""

    output: ReportOutput
    skipped: list[Entry] = field(default_factory=list)


def report_summary(summary: str | Path | pd.DataFrame | Summary, out_dir: str | Path,
                   submissions: str | Path | None = None, data: str | Path = DEFAULT_VERSION,
                   bootstrap: int = DEFAULT_BOOTSTRAP, seed: int = 0, registry: bool = True,
                   progress: Callable[[str], None] | None = None) -> SummaryReport:
    """Write the report of ``summary`` into ``out_dir``.

    Table 1's metadata comes from the registered plugins (``registry``) and, with ``submissions``,
    from each entry's meta.json, which wins field by field; the entries are then scored against
    ``data`` (``bootstrap`` resamples, ``seed``) for the confusion matrices of the models in the summary.
    """
    table = as_summary(summary)
    meta = registry_meta(table.models()) if registry else {}
    matrices = None
    skipped: list[Entry] = []
    if submissions is not None:
        board = build_leaderboard(submissions, data=data, bootstrap=bootstrap, seed=seed, progress=progress)
        meta = merge_meta({s.entry.name: s.meta for s in board.standings}, meta)
        matrices = {k: v for k, v in confusions(board).items() if k in table.models()}
        skipped = list(board.rejected)
    source = str(summary) if isinstance(summary, str | Path) else None
    return SummaryReport(build_report(table, out_dir, meta=meta, confusions=matrices, source=source), skipped)
