"""Write a :class:`~hint_eval.leaderboard.Leaderboard` as ``leaderboard.md``, ``leaderboard.csv`` and ``index.html``.

The output folder also gets ``summary.csv`` (every scored entry's long-form summary, so
``hint-eval report`` can be rerun on it) and ``report/`` (the paper's tables and figures for
the scored entries); the page inlines those figures. Every file goes to a temporary name
first and is renamed into place.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hint_eval.leaderboard.headroom import entry_headroom, format_headroom, headroom_sentence
from hint_eval.leaderboard.html import render_page
from hint_eval.leaderboard.labels import rank_label, stamp_text
from hint_eval.leaderboard.ranking import METRIC_BY_KEY, Leaderboard, LeaderboardMetric, Standing, confusions
from hint_eval.report.build import build_report
from hint_eval.report.data import Estimate
from hint_eval.report.tables import MODALITY_NAMES, format_number
from hint_eval.scoring.results import STAMP_COLUMNS
from schemas.kit.atomic import write_bytes_atomically

DIRECTION_WORDS = {"higher": "higher is better", "lower": "lower is better"}


def format_score(est: Estimate | None, metric: LeaderboardMetric) -> str:
    """``"82.3 [79.1, 85.0]"`` in the metric's unit, ``"n/a"`` when missing."""
    if est is None:
        return "n/a"
    text = format_number(est.value * metric.scale, metric.digits)
    if est.has_interval:
        text += (f" [{format_number(est.ci_low * metric.scale, metric.digits)}, "  # type: ignore[operator]
                 f"{format_number(est.ci_high * metric.scale, metric.digits)}]")  # type: ignore[operator]
    return text


def format_vs_above(standing: Standing) -> str:
    """The paired-bootstrap difference of the ranking score to the entry above, in percentage points."""
    cmp = standing.vs_above
    if cmp is None:
        return ""
    verdict = "separable" if cmp.separable else "not separable"
    return f"+{100 * cmp.diff:.1f} pp [{100 * cmp.ci_low:.1f}, {100 * cmp.ci_high:.1f}] {verdict}"


def _latency_text(standing: Standing) -> str:
    metric = METRIC_BY_KEY["latency_cpu_ms"]
    text = format_score(standing.scores["latency_cpu_ms"], metric)
    return text if text == "n/a" or not standing.latency_source else f"{text} ({standing.latency_source})"


def leaderboard_markdown(board: Leaderboard) -> str:
    """The leaderboard as Markdown: rules, ranked table, rejected entries."""
    metrics = board.metrics
    ranked_by = metrics[0].header.split(" (")[0].lower()
    lines = ["# HINT-Bench leaderboard", "",
             f"Dataset version **{board.data}**. Ranked by {board.ranking.words}. Intervals are 95 % bootstrap "
             f"intervals over test episodes. Each entry is compared with the one above it by a paired bootstrap over "
             f"episodes ({board.bootstrap} resamples, seed {board.seed}); entries whose {ranked_by} difference is "
             "not separable from 0 share a rank (`=n`).", "",
             "Directions: " + "; ".join(f"{m.header}: {DIRECTION_WORDS[m.direction]}" for m in metrics) + ".", "",
             f"Made with: {stamp_text(board)}.", ""]
    header = ["Rank", "Model", *(m.header for m in metrics[:-1]), "Latency CPU (ms)", "vs entry above",
              "Modality", "Params"]
    lines += ["| " + " | ".join(header) + " |", "|" + "|".join(["---"] * len(header)) + "|"]
    for s in board.standings:
        cells = [rank_label(s), s.entry.name, *(format_score(s.scores[m.key], m) for m in metrics[:-1]),
                 _latency_text(s), format_vs_above(s), MODALITY_NAMES.get(s.meta.modality, s.meta.modality),
                 "" if s.meta.parameters is None else f"{s.meta.parameters:,}"]
        lines.append("| " + " | ".join(cells) + " |")
    if not board.standings:
        lines.append("| – | (no scored entries) |" + " |" * (len(header) - 2))
    unranked = [s for s in board.standings if s.rank is None]
    if unranked:
        lines += ["", f"Unranked (scored but without a sigma-0 {ranked_by}): "
                  + "; ".join(f"{s.entry.name}: {s.entry.reason}" for s in unranked) + "."]
    lines += ["", "## Headroom to the latent ceiling", "", headroom_sentence(board)]
    if board.audit.has_ceiling and board.standings:
        lines += ["", "| Rank | Model | Early-score headroom (pp) |", "|---|---|---|"]
        lines += [f"| {rank_label(s)} | {s.entry.name} | {format_headroom(entry_headroom(board, s))} |"
                  for s in board.standings]
    lines += ["", "## Rejected entries", ""]
    if board.rejected:
        lines += ["| Folder | Model | Reason |", "|---|---|---|"]
        for e in board.rejected:
            lines.append(f"| {e.folder.name} | {e.name} | {e.reason.replace('|', '/')} |")
    else:
        lines.append("None.")
    return "\n".join(lines) + "\n"


CSV_HEAD = ["rank", "rank_shown", "shared_rank", "status", "model", "folder"]


def leaderboard_csv(board: Leaderboard) -> str:
    """The leaderboard as CSV (numbers in the shown units: %, s, pp, ms), rejected entries last."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    metric_cols = [c for m in board.metrics for c in (m.key, f"{m.key}_ci_low", f"{m.key}_ci_high")]
    stamp = [str(board.stamp.get(c, "")) for c in STAMP_COLUMNS]
    writer.writerow([*CSV_HEAD, *metric_cols, "latency_source", "headroom_pp", "headroom_ci_low_pp",
                     "headroom_ci_high_pp", "diff_vs_above_pp", "diff_ci_low_pp",
                     "diff_ci_high_pp", "separable_from_above", "modality", "parameters", "hardware", "code_url",
                     "reason", "ranked_by", *STAMP_COLUMNS])

    def num(x: float | None, scale: float) -> Any:
        return "" if x is None else round(x * scale, 6)

    for s in board.standings:
        values: list[Any] = []
        for m in board.metrics:
            est = s.scores[m.key]
            values += ["", "", ""] if est is None else [num(est.value, m.scale), num(est.ci_low, m.scale),
                                                        num(est.ci_high, m.scale)]
        cmp = s.vs_above
        room = entry_headroom(board, s)
        writer.writerow([
            "" if s.rank is None else s.rank, rank_label(s), s.shared, s.entry.status, s.entry.name,
            s.entry.folder.name, *values, s.latency_source,
            *(["", "", ""] if room is None else [num(room.value, 100), num(room.ci_low, 100), num(room.ci_high, 100)]),
            *(["", "", "", ""] if cmp is None else [num(cmp.diff, 100), num(cmp.ci_low, 100), num(cmp.ci_high, 100),
                                                     cmp.separable]),
            s.meta.modality, "" if s.meta.parameters is None else s.meta.parameters, s.meta.hardware,
            s.meta.code_url, s.entry.reason, board.ranking.key, *stamp,
        ])
    for e in board.rejected:
        writer.writerow(["", "", "", "rejected", e.name, e.folder.name, *([""] * len(metric_cols)), "", "", "", "",
                         "", "", "", "", str(e.meta.get("modality", "")), "", "", "", e.reason, board.ranking.key,
                         *stamp])
    return buf.getvalue()


@dataclass
class LeaderboardOutput:
    """What :func:`write_leaderboard` wrote."""

    out_dir: Path
    files: list[Path] = field(default_factory=list)


def write_leaderboard(board: Leaderboard, out_dir: str | Path) -> LeaderboardOutput:
    """Write leaderboard.md, leaderboard.csv, index.html, summary.csv and report/ into ``out_dir``."""
    out = LeaderboardOutput(Path(out_dir))
    figures: dict[str, bytes] = {}
    if board.standings:
        meta = {s.entry.name: s.meta for s in board.standings}
        report = build_report(board.summary_table(), out.out_dir / "report", meta=meta, confusions=confusions(board),
                              source=f"leaderboard of {len(board.standings)} entries", audit=board.audit)
        out.files += report.files
        figures = report.figures
        summary_path = out.out_dir / "summary.csv"
        write_bytes_atomically(summary_path, board.stamped_summary.to_csv(index=False))
        out.files.append(summary_path)
    for name, content in (("leaderboard.md", leaderboard_markdown(board)),
                          ("leaderboard.csv", leaderboard_csv(board)),
                          ("index.html", render_page(board, figures))):
        path = out.out_dir / name
        write_bytes_atomically(path, content)
        out.files.append(path)
    return out
