"""The report's decision tables (issue 22): commitment rules, decision cost and stability, scenario slices.

Built like :mod:`hint_eval.report.tables` (one :class:`~hint_eval.report.tables.Table` each, numbers
with their 95 % interval, ``n/a`` with the scorer's reason, never 0), at the reference noise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import pandas as pd

from hint_eval.errors import ReportError
from hint_eval.report.data import REFERENCE_NOISE, Estimate, Summary
from hint_eval.report.tables import ColumnSpec, Table
from hint_eval.scoring.metrics import COMMIT_TAUS, COST_ALPHAS

RULES: tuple[tuple[str, str], ...] = (("5 equal", ""), *((f"tau {t:g}", f"_tau{t:g}") for t in COMMIT_TAUS),
                                      ("area over tau", "_tau_area"))
"""(label, metric-name suffix) of each commitment rule, then their area over tau."""


def rule_estimates(summary: Summary, model: str, suffix: str, noise: float = REFERENCE_NOISE
                   ) -> tuple[Estimate | None, Estimate | None, Estimate | None]:
    """(commit accuracy, earliness, harmonic mean) of one rule (metric-name ``suffix``) of ``model``."""
    return tuple(summary.get(model, f"commit_{m}{suffix}", "episode", None, noise)  # type: ignore[return-value]
                 for m in ("accuracy", "earliness", "hm"))


def table_commit(summary: Summary) -> Table:
    """Each model's commitment under every rule: accuracy, earliness and harmonic mean (sigma 0)."""
    columns = [ColumnSpec("rule", "Rule", text=True), ColumnSpec("commit_accuracy", "Accuracy (%)", scale=100.0,
                                                                 note="commit"),
               ColumnSpec("commit_earliness", "Earliness (%)", scale=100.0, note="commit"),
               ColumnSpec("commit_hm", "HM (%)", scale=100.0, note="commit")]
    table = Table("table_commit", f"Commitment (sigma = {REFERENCE_NOISE:g}): the plain rule (5 equal predictions) "
                  "and the confident rule (5 equal predictions whose top probability is at least tau), each by 10 s; "
                  "the last row of each model is the normalized area over tau.", columns, [])
    for model in summary.models():
        for label, suffix in RULES:
            cells: list[Any] = [label, *rule_estimates(summary, model, suffix)]
            r = len(table.rows)
            for c, spec in enumerate(columns[1:], start=1):
                if cells[c] is None:
                    metric = f"{spec.key}{suffix}"
                    table.cell_notes[(r, c)] = summary.note(model, metric, "episode", None) or spec.note
            table.rows.append((model, cells))
    return table


COST_COLUMNS: tuple[tuple[ColumnSpec, tuple[str, str]], ...] = (
    *((ColumnSpec(f"avg_cost_alpha{a:g}", f"AvgCost a={a:g}", digits=3, note="commit"),
       (f"avg_cost_alpha{a:g}", "episode")) for a in COST_ALPHAS),
    (ColumnSpec("avg_cost_area", "AvgCost area", digits=3, note="commit"), ("avg_cost_area", "episode")),
    (ColumnSpec("hard_spatial", "Hard spatial (%)", scale=100.0), ("hard_accuracy", "spatial")),
    (ColumnSpec("hard_temporal", "Hard temporal (%)", scale=100.0), ("hard_accuracy", "temporal")),
    (ColumnSpec("hard_episode", "Hard all (%)", scale=100.0), ("hard_accuracy", "episode")),
    (ColumnSpec("flip_rate", "Flips/s ref", digits=3, note="tail"), ("flip_rate", "reference")),
)
"""The cost table's columns and the (metric, trigger_type) each reads (trigger_value empty)."""


def table_cost(summary: Summary) -> Table:
    """Decision cost over alpha (lower is better), per-episode hard accuracy and flip rate (sigma 0)."""
    columns = [spec for spec, _ in COST_COLUMNS]
    table = Table("table_cost", f"Decision cost and stability (sigma = {REFERENCE_NOISE:g}): AvgCost at alpha per "
                  "second of delay (the cheapest commitment rule's error + alpha x mean delay; lower is better) and "
                  "its area over log alpha; hard accuracy (an episode is right only if all its snapshots of that "
                  "type are); flips per second after the reference snapshots.", columns, [])
    for model in summary.models():
        cells: list[Any] = [summary.get(model, metric, ttype, None) for _, (metric, ttype) in COST_COLUMNS]
        r = len(table.rows)
        for c, (spec, (metric, ttype)) in enumerate(COST_COLUMNS):
            if cells[c] is None:
                table.cell_notes[(r, c)] = summary.note(model, metric, ttype, None) or spec.note
        table.rows.append((model, cells))
    return table


SLICE_METRICS: tuple[tuple[ColumnSpec, tuple[str, str]], ...] = (
    (ColumnSpec("accuracy", "Ref acc (%)", scale=100.0), ("reference", "accuracy")),
    (ColumnSpec("auc_spatial", "AUC spatial (%)", scale=100.0, note="auc"), ("spatial", "accuracy_auc")),
    (ColumnSpec("auc_temporal", "AUC temporal (%)", scale=100.0, note="auc"), ("temporal", "accuracy_auc")),
)


def slice_names(slices: pd.DataFrame) -> list[str]:
    """The slices a table holds, in order of appearance."""
    return list(dict.fromkeys(slices["by"].astype(str))) if len(slices) else []


def table_slice(slices: pd.DataFrame, by: str, models: Sequence[str]) -> Table:
    """One slice per model and level at sigma 0: reference accuracy and both accuracy AUCs, with intervals."""
    columns = [ColumnSpec("level", "Level", text=True), ColumnSpec("range", "Range", text=True),
               ColumnSpec("episodes", "Episodes", text=True), *(spec for spec, _ in SLICE_METRICS)]
    table = Table(f"table_slice_{by}", f"Slice by {by} (sigma = {REFERENCE_NOISE:g}; from the release's private "
                  "truth, hint-eval score --by): accuracy at the reference condition and both accuracy AUCs per "
                  "level.", columns, [])
    rows = slices[(slices["by"].astype(str) == by) & (slices["noise"].astype(float).sub(REFERENCE_NOISE).abs() < 1e-9)]
    for model in models:
        own = rows[rows["model"].astype(str) == model]
        for level, group in own.groupby("level", sort=False):
            keyed = group.set_index(group["trigger_type"].astype(str) + "/" + group["metric"].astype(str))
            cells: list[Any] = [str(level), str(group["range"].iloc[0]), str(int(group["episodes"].iloc[0]))]
            r = len(table.rows)
            for c, (spec, (ttype, metric)) in enumerate(SLICE_METRICS, start=3):
                est = _estimate(keyed, f"{ttype}/{metric}")
                if est is None:
                    table.cell_notes[(r, c)] = spec.note
                cells.append(est)
            table.rows.append((model, cells))
    return table


def _estimate(rows: pd.DataFrame, key: str) -> Estimate | None:
    if key not in rows.index:
        return None
    row = rows.loc[key]
    value = float(row["value"])
    if math.isnan(value):
        return None
    lo, hi = (float(row[c]) for c in ("ci_low", "ci_high"))
    return Estimate(value, None if math.isnan(lo) else lo, None if math.isnan(hi) else hi, int(row["n"]))


def slice_tables(summary: Summary, by: Sequence[str] | None = None, source: str = "the summary") -> list[Table]:
    """A table per slice: those named in ``by`` (ReportError for one the summary lacks), or every slice it has."""
    have = slice_names(summary.slices)
    wanted = list(dict.fromkeys(by)) if by else have
    lacking = [b for b in wanted if b not in have]
    if lacking:
        raise ReportError(
            f"the report was asked for --by {' --by '.join(lacking)}, but {source} has no such slice "
            f"({'it has ' + ', '.join(have) if have else 'it has none'}). Slices come from the release's private "
            "truth when a submission is scored: write them with 'hint-eval score SUBMISSION --by "
            f"{lacking[0]} --out SUMMARY' (they go to <SUMMARY stem>.slices.csv beside it), or pass --submissions "
            "DIR so the report scores the entries with them.")
    return [table_slice(summary.slices, b, summary.models()) for b in wanted]
