"""The paper's Tables 1-3 built from a :class:`~hint_eval.report.data.Summary`, as Markdown and CSV.

Layout follows the paper: Table 1 (modality, architecture, trainable, CPU and GPU latency),
Table 2 (accuracy, precision, recall, F1 at the reference condition; spatial MTCP at 1-5 m),
Table 3 (temporal MTCP at 1-9 s; reference accuracy at each noise level). Each number carries
its 95 % interval where the summary has one (``82.3 [79.1, 85.0]``); a missing number is
``n/a`` with a lettered footnote that says why, never 0.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from hint_eval.report.data import (
    NOISE_LEVELS,
    REFERENCE_NOISE,
    SPATIAL,
    TEMPORAL,
    Estimate,
    Summary,
)

MODALITY_NAMES = {"lidar": "LiDAR", "skeleton": "Skeleton", "both": "Both"}

NOTES: dict[str, str] = {
    "latency": "not measured on this device: the summary has no latency row for it.",
    "mtcp": "MTCP missing: no snapshot at this trigger for this model, or the submission lacks the frames from "
    "the trigger to the episode end that MTCP needs (docs/design.md section 6). Reported as missing, never as 0.",
    "metric": "not in the summary: the submission leaves out this noise level, or the cell has no snapshots.",
    "self": "self-reported in the submission's meta.json, not measured by the runner.",
    "commit": "commitment metrics missing: the submission lacks some frame of the first 10 s of a test episode "
    "(frames 0-100), which they need (docs/evaluation.md). Reported as missing, never as 0.",
    "tail": "missing: the submission lacks the frames from the trigger to the episode end that MTCP and the "
    "stable-wrong rate need (docs/design.md section 6). Reported as missing, never as 0.",
    "auc": "missing: fewer than two trigger values of this type have snapshots, or the noise level was not "
    "submitted.",
    "meta": "Blank modality, architecture or trainable: no metadata was found for that model. Pass --submissions "
    "DIR (entries with meta.json) or install the model's plugin to fill them.",
}


@dataclass(frozen=True)
class ModelMeta:
    """What Table 1 and the leaderboard show about a model besides its scores."""

    modality: str = ""
    architecture: str = ""
    trainable: bool | None = None
    parameters: int | None = None
    hardware: str = ""
    code_url: str = ""
    latency_source: dict[str, str] = field(default_factory=dict)
    """device -> "measured" or "self-reported"."""


@dataclass(frozen=True)
class ColumnSpec:
    """One column of a table: its header, CSV key and how its numbers are shown."""

    key: str
    header: str
    digits: int = 1
    scale: float = 1.0
    note: str = "metric"
    text: bool = False


@dataclass
class Table:
    """A rendered table: one row per model, cells are text, an :class:`Estimate` or ``None``."""

    name: str
    title: str
    columns: list[ColumnSpec]
    rows: list[tuple[str, list[Any]]]
    cell_notes: dict[tuple[int, int], str] = field(default_factory=dict)
    extra_notes: list[str] = field(default_factory=list)

    def _letters(self) -> dict[str, str]:
        used = list(dict.fromkeys(self.cell_notes.values()))
        return {key: chr(ord("a") + i) for i, key in enumerate(used)}

    def to_markdown(self) -> str:
        """The table as GitHub Markdown with its footnotes."""
        letters = self._letters()
        lines = [f"**{self.title}**", "", "| Model | " + " | ".join(c.header for c in self.columns) + " |",
                 "|---|" + "|".join("---" if c.text else "---:" for c in self.columns) + "|"]
        for r, (model, cells) in enumerate(self.rows):
            shown = []
            for c, (spec, cell) in enumerate(zip(self.columns, cells, strict=True)):
                text = format_cell(cell, spec)
                if (r, c) in self.cell_notes:
                    text = f"{text} ({letters[self.cell_notes[(r, c)]]})"
                shown.append(text)
            lines.append(f"| {model} | " + " | ".join(shown) + " |")
        notes = [f"({letter}) {NOTES.get(key, key)}" for key, letter in letters.items()]
        notes += self.extra_notes
        if notes:
            lines += [""] + [f"{n}  " for n in notes]
        return "\n".join(lines) + "\n"

    def to_csv(self) -> str:
        """The table as CSV in the same layout: a number column plus ``_ci_low``/``_ci_high`` for each metric."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        header = ["model"]
        for spec in self.columns:
            header += [spec.key] if spec.text else [spec.key, f"{spec.key}_ci_low", f"{spec.key}_ci_high"]
        writer.writerow(header)
        for model, cells in self.rows:
            row: list[Any] = [model]
            for spec, cell in zip(self.columns, cells, strict=True):
                if spec.text:
                    row.append("" if cell is None else cell)
                elif isinstance(cell, Estimate):
                    row += [_round(cell.value * spec.scale, spec.digits + 2),
                            "" if cell.ci_low is None else _round(cell.ci_low * spec.scale, spec.digits + 2),
                            "" if cell.ci_high is None else _round(cell.ci_high * spec.scale, spec.digits + 2)]
                else:
                    row += ["", "", ""]
            writer.writerow(row)
        return buf.getvalue()


def _round(x: float, digits: int) -> float:
    return round(float(x), digits)


def latency_digits(value: float) -> int:
    """Decimals for a latency in ms: three below 0.1 ms (the paper prints 0.005), two above."""
    return 3 if abs(value) < 0.1 else 2


def format_number(value: float, digits: int) -> str:
    """``value`` with ``digits`` decimals."""
    return f"{value:.{digits}f}"


def format_cell(cell: Any, spec: ColumnSpec) -> str:
    """A cell as shown in Markdown: text, ``"82.3 [79.1, 85.0]"``, ``"82.3"`` or ``"n/a"``."""
    if spec.text:
        return "" if cell is None else str(cell)
    if not isinstance(cell, Estimate):
        return "n/a"
    digits = latency_digits(cell.value) if spec.note == "latency" else spec.digits
    text = format_number(cell.value * spec.scale, digits)
    if cell.has_interval:
        text += (f" [{format_number(cell.ci_low * spec.scale, digits)}, "  # type: ignore[operator]
                 f"{format_number(cell.ci_high * spec.scale, digits)}]")  # type: ignore[operator]
    return text


def _build(name: str, title: str, summary: Summary, models: list[str], columns: list[ColumnSpec],
           lookup: Callable[[str, ColumnSpec], Any], why: Callable[[str, ColumnSpec], str | None]) -> Table:
    """Fill a table; a missing number gets the summary's own reason (JSON twin) or the column's generic note."""
    table = Table(name=name, title=title, columns=columns, rows=[])
    for r, model in enumerate(models):
        cells = []
        for c, spec in enumerate(columns):
            cell = lookup(model, spec)
            if cell is None and not spec.text:
                table.cell_notes[(r, c)] = why(model, spec) or spec.note
            cells.append(cell)
        table.rows.append((model, cells))
    return table


def table1(summary: Summary, meta: Mapping[str, ModelMeta] | None = None) -> Table:
    """Table 1: modality, architecture, trainable, CPU and GPU latency (mean ms per frame)."""
    meta = meta or {}
    models = summary.models()
    columns = [
        ColumnSpec("modality", "Modality", text=True), ColumnSpec("architecture", "Architecture", text=True),
        ColumnSpec("trainable", "Trainable", text=True),
        ColumnSpec("latency_cpu_ms", "Latency CPU (ms)", digits=2, note="latency"),
        ColumnSpec("latency_gpu_ms", "Latency GPU (ms)", digits=2, note="latency"),
    ]

    def lookup(model: str, spec: ColumnSpec) -> Any:
        m = meta.get(model, ModelMeta())
        if spec.key == "modality":
            return MODALITY_NAMES.get(m.modality, m.modality)
        if spec.key == "architecture":
            return m.architecture
        if spec.key == "trainable":
            return "" if m.trainable is None else ("Yes" if m.trainable else "No")
        return summary.latency(model, "cpu" if spec.key == "latency_cpu_ms" else "gpu")

    def why(model: str, spec: ColumnSpec) -> str | None:
        device = "cpu" if spec.key == "latency_cpu_ms" else "gpu"
        return summary.note(model, "latency_ms_mean", "all", None, None, device)

    table = _build("table1", "Table 1: Model summary (latency: mean forward time per frame, ms).",
                   summary, models, columns, lookup, why)
    for r, model in enumerate(models):
        for c, device in ((3, "cpu"), (4, "gpu")):
            src = meta.get(model, ModelMeta()).latency_source.get(device) or summary.latency_sources.get(
                (model, device))
            if src == "self-reported" and table.rows[r][1][c] is not None:
                table.cell_notes[(r, c)] = "self"
    if any(not (meta.get(m) and meta[m].modality) for m in models):
        table.extra_notes.append(NOTES["meta"])
    return table


def table2(summary: Summary) -> Table:
    """Table 2: accuracy, precision, recall, F1 (%) at the reference condition; spatial MTCP (s) at 1-5 m."""
    columns = [ColumnSpec(m, h, digits=1, scale=100.0) for m, h in
               (("accuracy", "Acc (%)"), ("precision", "Prec (%)"), ("recall", "Rec (%)"), ("f1", "F1 (%)"))]
    columns += [ColumnSpec(f"mtcp_{r}m", f"MTCP {r} m (s)", digits=2, note="mtcp") for r in SPATIAL]

    def query(spec: ColumnSpec) -> tuple:
        if spec.key.startswith("mtcp_"):
            return ("mtcp", "spatial", float(spec.key[5:-1]), REFERENCE_NOISE)
        return (spec.key, "reference", None, REFERENCE_NOISE)

    return _build("table2", "Table 2: Classification metrics (%) at the reference condition (3 m and 5 s, "
                  "sigma = 0) and spatial-trigger MTCP (s) at each distance.", summary, summary.models(), columns,
                  lambda model, spec: summary.get(model, *query(spec)),
                  lambda model, spec: summary.note(model, *query(spec)))


def table3(summary: Summary) -> Table:
    """Table 3: temporal MTCP (s) at 1-9 s; reference accuracy (%) at each noise sigma."""
    columns = [ColumnSpec(f"mtcp_{t}s", f"MTCP {t} s (s)", digits=2, note="mtcp") for t in TEMPORAL]
    columns += [ColumnSpec(f"accuracy_sigma_{s:g}", f"Acc sigma={s:g} (%)", digits=1, scale=100.0)
                for s in NOISE_LEVELS]

    def query(spec: ColumnSpec) -> tuple:
        if spec.key.startswith("mtcp_"):
            return ("mtcp", "temporal", float(spec.key[5:-1]), REFERENCE_NOISE)
        return ("accuracy", "reference", None, float(spec.key.rsplit("_", 1)[1]))

    return _build("table3", "Table 3: Temporal-trigger MTCP (s) at each time (sigma = 0) and accuracy (%) at the "
                  "reference condition versus noise sigma (m).", summary, summary.models(), columns,
                  lambda model, spec: summary.get(model, *query(spec)),
                  lambda model, spec: summary.note(model, *query(spec)))


EARLY_COLUMNS: tuple[tuple[ColumnSpec, tuple[str, str]], ...] = (
    (ColumnSpec("accuracy_auc_spatial", "AUC spatial (%)", scale=100.0, note="auc"), ("accuracy_auc", "spatial")),
    (ColumnSpec("accuracy_auc_temporal", "AUC temporal (%)", scale=100.0, note="auc"), ("accuracy_auc", "temporal")),
    (ColumnSpec("commit_accuracy", "Commit acc (%)", scale=100.0, note="commit"), ("commit_accuracy", "episode")),
    (ColumnSpec("commit_earliness", "Commit earliness (%)", scale=100.0, note="commit"),
     ("commit_earliness", "episode")),
    (ColumnSpec("commit_hm", "Commit HM (%)", scale=100.0, note="commit"), ("commit_hm", "episode")),
    (ColumnSpec("commit_hm_tau_area", "Confident commit HM (%)", scale=100.0, note="commit"),
     ("commit_hm_tau_area", "episode")),
    (ColumnSpec("mtcp", "MTCP ref (s)", digits=2, note="tail"), ("mtcp", "reference")),
    (ColumnSpec("never_correct_rate", "Never correct (%)", scale=100.0, note="tail"),
     ("never_correct_rate", "reference")),
    (ColumnSpec("stable_wrong_rate", "Stable wrong (%)", scale=100.0, note="tail"), ("stable_wrong_rate", "reference")),
    (ColumnSpec("ece", "ECE (%)", scale=100.0), ("ece", "reference")),
)
"""The early-recognition table's columns and the (metric, trigger_type) each reads; trigger_value is empty."""


def table_early(summary: Summary) -> Table:
    """Early recognition per model and noise level: both accuracy AUCs, the commitment metrics, and MTCP,
    never-correct and stable-wrong rates and ECE at the reference condition.

    A noise level a model was not scored at gets no row (Table 3 shows which were submitted).
    """
    columns = [ColumnSpec("noise", "sigma (m)", text=True), *(spec for spec, _ in EARLY_COLUMNS)]
    table = Table(name="table_early", title="Early recognition: normalized area under accuracy against trigger "
                  "distance and time (AUC), commitment on the first 5 equal predictions by 10 s (accuracy, "
                  "earliness, harmonic mean; and the harmonic mean's area over tau when the 5 must also be at least "
                  "tau confident), and at the reference condition MTCP, never-correct and stable-wrong "
                  "rates and expected calibration error (15 bins).", columns=columns, rows=[])
    skipped = []
    for model in summary.models():
        for noise in NOISE_LEVELS:
            cells: list[Any] = [f"{noise:g}"]
            cells += [summary.get(model, metric, ttype, None, noise) for _, (metric, ttype) in EARLY_COLUMNS]
            scored = summary.reference(model, "accuracy", noise) is not None or any(
                isinstance(c, Estimate) for c in cells[1:])
            if not scored:
                skipped.append(f"{model} at sigma {noise:g}")
                continue
            r = len(table.rows)
            for c, (spec, (metric, ttype)) in enumerate(EARLY_COLUMNS, start=1):
                if cells[c] is None:
                    table.cell_notes[(r, c)] = summary.note(model, metric, ttype, None, noise) or spec.note
            table.rows.append((model, cells))
    if skipped:
        table.extra_notes.append(f"No row for {', '.join(skipped)}: not scored at that noise level.")
    return table


def all_tables(summary: Summary, meta: Mapping[str, ModelMeta] | None = None) -> list[Table]:
    """Tables 1, 2 and 3 and the early-recognition table."""
    return [table1(summary, meta), table2(summary), table3(summary), table_early(summary)]

