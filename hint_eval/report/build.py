"""``hint-eval report``: the paper's Tables 1-3, the figures and the side-by-side with the paper.

:func:`build_report` turns a summary (CSV path, DataFrame or :class:`Summary`) into a folder::

    report.md                  everything below in one page
    table1.md table1.csv       Table 1 (modality, architecture, trainable, CPU / GPU latency)
    table2.md table2.csv       Table 2 (reference accuracy, precision, recall, F1; spatial MTCP)
    table3.md table3.csv       Table 3 (temporal MTCP; accuracy versus noise)
    table_early.md/.csv        early recognition per noise level (AUCs, commitment, MTCP, ECE)
    table_commit.md/.csv       commitment under every rule (plain; confident at each tau; area over tau)
    table_cost.md/.csv         decision cost over alpha, per-episode hard accuracy, flip rate
    table_slice_<by>.md/.csv   one per scenario slice the summary carries (hint-eval score --by)
    comparison.md comparison.csv   our numbers against the paper's
    table_headroom.md .csv     headroom to the release audit's latent ceiling (when an audit is given)
    figures/*.png              accuracy vs distance / time, MTCP curves, accuracy vs noise,
                               the commitment Pareto front, reliability diagrams,
                               confusion matrices (only when per-snapshot predictions are given),
                               accuracy vs distance with the audit's ceiling and probes (when it has them);
                               drawn with matplotlib, the 'figures' extra (without it the report
                               is the tables and the comparison, and its notes say so)

Every file is written to a temporary name and renamed into place.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from hint_eval.report.ceiling import AuditFigures, ceiling_series, headroom_table
from hint_eval.report.data import Summary, check_summary
from hint_eval.report.decision import slice_tables, table_commit, table_cost
from hint_eval.report.paper import comparison_csv, comparison_markdown
from hint_eval.report.tables import ModelMeta, Table, all_tables
from schemas.kit.atomic import write_bytes_atomically
from schemas.kit.extras import install_hint

FIGURE_CAPTIONS: dict[str, str] = {
    "accuracy_vs_distance.png": "Accuracy versus distance at the spatial triggers, per model, with 95 % bands; the "
    "legend gives each accuracy_auc.",
    "accuracy_vs_time.png": "Accuracy versus elapsed time at the temporal triggers, per model, with 95 % bands; "
    "the legend gives each accuracy_auc.",
    "mtcp.png": "Mean time to correct prediction at each spatial and temporal trigger.",
    "accuracy_vs_noise.png": "Reference-condition accuracy at each noise level.",
    "confusion.png": "Confusion matrices at the reference condition.",
    "reliability.png": "Reliability diagram per model at the reference condition (sigma 0): accuracy against top "
    "probability in the 15 bins of ECE.",
    "commitment_pareto.png": "Commitment accuracy against earliness per model (sigma 0), one point per rule (5 equal "
    "predictions; confident at tau 0.5, 0.7, 0.9) with 95 % bars; the line joins each model's Pareto front.",
    "ceiling_vs_distance.png": "Accuracy versus distance at the spatial triggers with the audit's latent ceiling "
    "(dashed, 95 % band) and its probes (grey; none is a ceiling).",
}
NO_RELIABILITY_NOTE = ("The reliability diagrams are skipped: they need the reference condition's calibration bins, "
                       "which the summary's JSON twin (written by 'hint-eval score' and 'hint-eval run') or "
                       "--submissions provide; none was found.")
NO_FIGURES_NOTE = ("No figures were drawn: they need matplotlib, which the core install leaves out (the "
                   "'figures' extra). The tables and the comparison are complete. Install it with: "
                   f"{install_hint('figures')}")
NO_AUDIT_FIGURE_NOTE = ("The ceiling figure is skipped: the release's audit gives neither a latent ceiling nor "
                        "probe figures per trigger ({why}).")
NO_CONFUSION_NOTE = ("The confusion-matrix figure is skipped: it needs per-snapshot predictions, which a summary "
                     "CSV does not hold. Pass --submissions DIR (folders with predictions and meta.json) to draw it.")


@dataclass
class ReportOutput:
    """What :func:`build_report` wrote."""

    out_dir: Path
    files: list[Path] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    figures: dict[str, bytes] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def as_summary(summary: str | Path | pd.DataFrame | Summary) -> Summary:
    """A :class:`Summary` from a CSV path, a long-form DataFrame or a Summary."""
    if isinstance(summary, Summary):
        return summary
    if isinstance(summary, pd.DataFrame):
        return Summary(check_summary(summary))
    return Summary.from_csv(summary)


def provenance_lines(summary: Summary) -> list[str]:
    """"Scored with" lines from the summary's stamp columns (one per distinct stamp), or none without them."""
    from hint_eval.scoring.results import STAMP_COLUMNS

    df = summary.df
    if not set(STAMP_COLUMNS) <= set(df.columns):
        return []
    stamps = df[["model", *STAMP_COLUMNS]].astype(str).drop_duplicates(STAMP_COLUMNS)
    lines = []
    for row in stamps.itertuples(index=False):
        models = sorted(set(df.loc[(df[STAMP_COLUMNS].astype(str) == list(row[1:])).all(axis=1), "model"]))
        described = ", ".join(f"{c.replace('_', ' ')} {v}" for c, v in zip(STAMP_COLUMNS, row[1:], strict=True)
                              if v not in ("", "nan"))
        if described:
            lines.append(f"Scored with {described} ({', '.join(models)}).")
    return [*lines, ""] if lines else []


def report_markdown(summary: Summary, tables: list[Table], figures: Mapping[str, bytes], notes: list[str],
                    source: str) -> str:
    """The one-page report: tables, figure links, side-by-side with the paper, notes."""
    parts = ["# HINT-Bench report", "",
             f"Source: `{source}`. Models: {', '.join(summary.models())}. Every number is followed by its 95 % "
             "bootstrap interval over episodes where the summary has one; `n/a` marks a missing number (the "
             "footnote says why), never a zero.", ""]
    parts += provenance_lines(summary)
    for table in tables:
        parts += [table.to_markdown(), ""]
    parts += ["## Figures", ""]
    for name in figures:
        parts += [f"![{FIGURE_CAPTIONS.get(name, name)}](figures/{name})", "", f"*{FIGURE_CAPTIONS.get(name, name)}*",
                  ""]
    parts += [comparison_markdown(summary)]
    if notes:
        parts += ["## Notes", "", *(f"- {n}" for n in notes), ""]
    return "\n".join(parts)


def draw_figures(summary: Summary, confusions: Mapping[str, np.ndarray] | None,
                 audit: AuditFigures | None = None) -> dict[str, bytes] | None:
    """The report's figures (name -> PNG), or None when matplotlib (the 'figures' extra) is not installed.

    With ``audit`` figures that hold a ceiling or probes, ``ceiling_vs_distance.png`` draws them beside the models.
    """
    if importlib.util.find_spec("matplotlib") is None:
        return None
    from hint_eval.report.figures import accuracy_with_ceiling, all_figures

    figures = all_figures(summary, confusions)
    bounds = ceiling_series(audit) if audit is not None else {}
    if bounds:
        figures["ceiling_vs_distance.png"] = accuracy_with_ceiling(summary, bounds)
    return figures


def build_report(summary: str | Path | pd.DataFrame | Summary, out_dir: str | Path,
                 meta: Mapping[str, ModelMeta] | None = None,
                 confusions: Mapping[str, np.ndarray] | None = None, source: str | None = None,
                 by: Sequence[str] | None = None, audit: AuditFigures | None = None) -> ReportOutput:
    """Write the report folder ``out_dir`` and return what was written.

    ``meta`` fills Table 1's metadata columns (blank without it); ``confusions`` maps a model
    to its 3x3 reference-condition confusion matrix (the figure is skipped without it). ``by``
    names the scenario slices to show (ReportError for one the summary lacks); without it every
    slice the summary carries is shown. ``audit`` (the release's audit figures,
    :func:`hint_eval.report.ceiling.release_audit`) adds the headroom table (which says "no ceiling
    measured for this release" when the audit has none) and the ceiling figure.
    """
    src = source or (str(summary) if isinstance(summary, str | Path) else "summary")
    summary = as_summary(summary)
    out = ReportOutput(Path(out_dir))
    sliced = slice_tables(summary, by, source=src)  # before anything is written
    out.tables = [*all_tables(summary, meta), table_commit(summary), table_cost(summary), *sliced]
    if audit is not None:
        out.tables.append(headroom_table(summary, audit))
    figures = draw_figures(summary, confusions, audit)
    out.figures = figures or {}
    if figures is None:
        out.notes.append(NO_FIGURES_NOTE)
    elif confusions is None:
        out.notes.append(NO_CONFUSION_NOTE)
    else:
        lacking = [m for m in summary.models() if m not in confusions]
        if lacking:
            out.notes.append(f"No confusion matrix for {', '.join(lacking)}: no scored entry with sigma-0 "
                             "predictions under that model name was given (the name is meta.json's 'model').")
    if figures is not None and "reliability.png" not in out.figures:
        out.notes.append(NO_RELIABILITY_NOTE)
    if figures is not None and audit is not None and "ceiling_vs_distance.png" not in out.figures:
        out.notes.append(NO_AUDIT_FIGURE_NOTE.format(why=audit.missing or "its probes have no trigger cells"))

    def put(name: str, content: str | bytes) -> None:
        path = out.out_dir / name
        write_bytes_atomically(path, content)
        out.files.append(path)

    for name, png in out.figures.items():
        put(f"figures/{name}", png)
    for table in out.tables:
        put(f"{table.name}.md", table.to_markdown())
        put(f"{table.name}.csv", table.to_csv())
    put("comparison.md", comparison_markdown(summary))
    put("comparison.csv", comparison_csv(summary))
    put("report.md", report_markdown(summary, out.tables, out.figures, out.notes, src))
    return out
