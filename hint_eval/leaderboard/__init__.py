"""Leaderboards: ranking scored submissions and writing them as CSV, Markdown and an HTML page;
the report of a summary whose entries are scored (:func:`report_summary`).

The public names below are imported on first use (:func:`schemas.kit.lazy.lazy_exports`).
"""

from __future__ import annotations

from schemas.kit.lazy import lazy_exports

_LAZY: dict[str, str] = {
    "build_leaderboard": "hint_eval.leaderboard.ranking:build_leaderboard",
    "Leaderboard": "hint_eval.leaderboard.ranking:Leaderboard",
    "Standing": "hint_eval.leaderboard.ranking:Standing",
    "METRICS": "hint_eval.leaderboard.ranking:METRICS",
    "write_leaderboard": "hint_eval.leaderboard.output:write_leaderboard",
    "LeaderboardOutput": "hint_eval.leaderboard.output:LeaderboardOutput",
    "render_page": "hint_eval.leaderboard.html:render_page",
    "report_summary": "hint_eval.leaderboard.summary_report:report_summary",
}

__all__ = sorted(_LAZY)
__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
