"""Reports: the paper's tables and figures from score summaries, and the comparison with the paper.

The public names below are imported on first use (:func:`schemas.kit.lazy.lazy_exports`).
"""

from __future__ import annotations

from schemas.kit.lazy import lazy_exports

_LAZY: dict[str, str] = {
    "build_report": "hint_eval.report.build:build_report",
    "as_summary": "hint_eval.report.build:as_summary",
    "ReportOutput": "hint_eval.report.build:ReportOutput",
    "Summary": "hint_eval.report.data:Summary",
    "read_summary": "hint_eval.report.data:read_summary",
    "Estimate": "hint_eval.report.data:Estimate",
    "ModelMeta": "hint_eval.report.tables:ModelMeta",
    "all_tables": "hint_eval.report.tables:all_tables",
    "all_figures": "hint_eval.report.figures:all_figures",
    "merge_meta": "hint_eval.report.meta:merge_meta",
    "registry_meta": "hint_eval.report.meta:registry_meta",
    "paper_results": "hint_eval.report.paper:paper_results",
}

__all__ = sorted(_LAZY)
__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
