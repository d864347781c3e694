"""Our numbers side by side with the paper's published Tables 1-3 (``paper_results.json``).

A paper number *reproduces* when it lies inside our 95 % interval for the same cell. The
paper gives no intervals, so "outside" means our interval excludes the published value, not
that the difference is significant both ways. Latency is compared as a ratio only: it was
measured on other hardware (the paper's i7-9700K and RTX 2070) and carries no interval. The
ranking check compares the order of the models that both have.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Any

from hint_eval.report.data import NOISE_LEVELS, SPATIAL, TEMPORAL, Estimate, Summary
from hint_eval.report.tables import format_number, latency_digits


@cache
def paper_results() -> dict[str, Any]:
    """The transcribed paper tables (see ``hint_eval/report/paper_results.json``)."""
    return json.loads(resources.files("hint_eval.report").joinpath("paper_results.json").read_text(encoding="utf-8"))


def paper_model(name: str) -> str | None:
    """The paper's key for our model ``name`` (aliases like ``tran`` and ``fuse`` resolve), or None."""
    paper = paper_results()
    key = paper["aliases"].get(name, name)
    return key if key in paper["models"] else None


@dataclass(frozen=True)
class Comparison:
    """One published number next to ours."""

    model: str
    quantity: str
    condition: str
    unit: str
    paper: float
    ours: Estimate | None
    scale: float

    @property
    def verdict(self) -> str:
        """``within``, ``above`` or ``below`` our interval; ``ratio`` for latency; ``missing``; ``no interval``."""
        if self.ours is None:
            return "missing"
        if self.unit == "ms":
            return "ratio"
        if not self.ours.has_interval:
            return "no interval"
        lo, hi = self.ours.ci_low * self.scale, self.ours.ci_high * self.scale  # type: ignore[operator]
        if lo <= self.paper <= hi:
            return "within"
        return "paper above" if self.paper > hi else "paper below"

    @property
    def ours_value(self) -> float | None:
        """Our value in the paper's unit."""
        return None if self.ours is None else self.ours.value * self.scale


def comparisons(summary: Summary) -> list[Comparison]:
    """Every published cell of Tables 1-3 for the models the summary shares with the paper."""
    paper = paper_results()
    out: list[Comparison] = []
    for model in summary.models():
        key = paper_model(model)
        if key is None:
            continue
        for metric, value in paper["table2_reference_percent"][key].items():
            out.append(Comparison(model, metric, "reference, sigma 0", "%", value,
                                  summary.reference(model, metric), 100.0))
        for r in SPATIAL:
            out.append(Comparison(model, "mtcp", f"spatial {r} m", "s", paper["table2_spatial_mtcp_s"][key][str(r)],
                                  summary.get(model, "mtcp", "spatial", r), 1.0))
        for t in TEMPORAL:
            out.append(Comparison(model, "mtcp", f"temporal {t} s", "s",
                                  paper["table3_temporal_mtcp_s"][key][str(t)],
                                  summary.get(model, "mtcp", "temporal", t), 1.0))
        for s in NOISE_LEVELS[1:]:  # sigma 0 repeats Table 2's accuracy
            out.append(Comparison(model, "accuracy", f"reference, sigma {s:g}", "%",
                                  paper["table3_noise_accuracy_percent"][key][str(s)],
                                  summary.reference(model, "accuracy", s), 100.0))
        for device in ("cpu", "gpu"):
            out.append(Comparison(model, "latency_ms_mean", device, "ms", paper["table1_latency_ms"][key][device],
                                  summary.latency(model, device), 1.0))
    return out


def _order(values: dict[str, float], higher_better: bool) -> list[str]:
    return sorted(values, key=lambda m: -values[m] if higher_better else values[m])


def kendall_tau(a: list[str], b: list[str]) -> float | None:
    """Kendall's tau between two orderings of the same items (None for fewer than two items)."""
    if len(a) < 2:
        return None
    pos = {m: i for i, m in enumerate(b)}
    concordant = discordant = 0
    for i in range(len(a)):
        for j in range(i + 1, len(a)):
            if pos[a[i]] < pos[a[j]]:
                concordant += 1
            else:
                discordant += 1
    return (concordant - discordant) / (concordant + discordant)


@dataclass(frozen=True)
class RankingCheck:
    """The model order by one quantity, ours against the paper's."""

    quantity: str
    ours: list[str]
    paper: list[str]

    @property
    def same(self) -> bool:
        """True when both orders agree exactly."""
        return self.ours == self.paper

    @property
    def tau(self) -> float | None:
        """Kendall's tau between the orders."""
        return kendall_tau(self.ours, self.paper)


def ranking_checks(summary: Summary) -> list[RankingCheck]:
    """Orders by reference accuracy, F1, MTCP at 3 m and accuracy drop at the largest sigma."""
    paper = paper_results()
    shared = {m: paper_model(m) for m in summary.models() if paper_model(m)}
    top_noise = NOISE_LEVELS[-1]
    specs = [
        ("accuracy (reference)", True, lambda m: summary.reference(m, "accuracy"),
         lambda k: paper["table2_reference_percent"][k]["accuracy"]),
        ("F1 (reference)", True, lambda m: summary.reference(m, "f1"),
         lambda k: paper["table2_reference_percent"][k]["f1"]),
        ("MTCP at 3 m", False, lambda m: summary.get(m, "mtcp", "spatial", 3),
         lambda k: paper["table2_spatial_mtcp_s"][k]["3"]),
        (f"accuracy drop at sigma {top_noise:g}", False, lambda m: _drop(summary, m, top_noise),
         lambda k: paper["table3_noise_accuracy_percent"][k]["0.0"]
         - paper["table3_noise_accuracy_percent"][k][str(top_noise)]),
    ]
    checks = []
    for quantity, higher, ours_of, paper_of in specs:
        ours = {m: est.value for m in shared if (est := ours_of(m)) is not None}
        if len(ours) < 2:
            continue
        theirs = {m: paper_of(shared[m]) for m in ours}
        checks.append(RankingCheck(quantity, _order(ours, higher), _order(theirs, higher)))
    return checks


def _drop(summary: Summary, model: str, noise: float) -> Estimate | None:
    drop = summary.reference(model, "accuracy_drop", noise)
    if drop is not None:
        return drop
    a0, a1 = summary.reference(model, "accuracy"), summary.reference(model, "accuracy", noise)
    return None if a0 is None or a1 is None else Estimate(a0.value - a1.value)


def _fmt(c: Comparison) -> str:
    if c.ours is None:
        return "n/a"
    digits = latency_digits(c.ours.value) if c.unit == "ms" else (1 if c.unit == "%" else 2)
    text = format_number(c.ours.value * c.scale, digits)
    if c.ours.has_interval and c.unit != "ms":
        text += (f" [{format_number(c.ours.ci_low * c.scale, digits)}, "  # type: ignore[operator]
                 f"{format_number(c.ours.ci_high * c.scale, digits)}]")  # type: ignore[operator]
    return text


def comparison_markdown(summary: Summary) -> str:
    """The side-by-side section: headline counts, per-number table, ranking agreement."""
    rows = comparisons(summary)
    paper = paper_results()
    lines = ["## Our numbers against the paper's", ""]
    if not rows:
        return "\n".join([*lines, "No model of this summary is one of the paper's six baselines "
                           f"({', '.join(paper['models'])}), so there is nothing to compare.", ""])
    scored = [c for c in rows if c.unit != "ms"]
    counts = {v: sum(c.verdict == v for c in scored) for v in ("within", "paper above", "paper below", "missing",
                                                               "no interval")}
    lines += [f"Of {len(scored)} published accuracy, precision, recall, F1 and MTCP numbers, "
              f"**{counts['within']} lie inside our 95 % interval** (reproduced), {counts['paper above']} are above "
              f"it, {counts['paper below']} below it, {counts['missing']} have no number of ours and "
              f"{counts['no interval']} have ours without an interval. Latency is shown as a ratio only: the paper "
              f"measured on {paper['hardware']['cpu']} and {paper['hardware']['gpu']}.", ""]
    checks = ranking_checks(summary)
    if checks:
        lines += ["| Ranking by | ours (best first) | paper (best first) | same order | Kendall tau |",
                  "|---|---|---|---|---:|"]
        for ch in checks:
            tau = "n/a" if ch.tau is None else f"{ch.tau:.2f}"
            lines.append(f"| {ch.quantity} | {' > '.join(ch.ours)} | {' > '.join(ch.paper)} | "
                         f"{'yes' if ch.same else 'no'} | {tau} |")
        lines.append("")
    lines += ["| Model | Quantity | Condition | Paper | Ours [95 % CI] | Ours - paper | Verdict |",
              "|---|---|---|---:|---:|---:|---|"]
    for c in rows:
        ours = c.ours_value
        if ours is None:
            diff = "n/a"
        elif c.unit == "ms":
            diff = f"x{ours / c.paper:.2f}" if c.paper else "n/a"
        else:
            diff = f"{ours - c.paper:+.{1 if c.unit == '%' else 2}f}"
        lines.append(f"| {c.model} | {c.quantity} ({c.unit}) | {c.condition} | {c.paper:g} | {_fmt(c)} | {diff} | "
                     f"{c.verdict} |")
    lines += ["", "Verdicts: *within* = the paper's number lies inside our 95 % bootstrap interval; *paper above* "
              "/ *paper below* = our interval excludes it; *ratio* = latency, ours divided by the paper's (other "
              "hardware, no interval); *missing* = the summary has no number for that cell.", ""]
    return "\n".join(lines)


def comparison_csv(summary: Summary) -> str:
    """The side-by-side as CSV: model, quantity, condition, unit, paper, ours, ci_low, ci_high, verdict."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["model", "quantity", "condition", "unit", "paper", "ours", "ours_ci_low", "ours_ci_high",
                     "verdict"])
    for c in comparisons(summary):
        ours = c.ours
        writer.writerow([c.model, c.quantity, c.condition, c.unit, c.paper,
                         "" if ours is None else round(ours.value * c.scale, 4),
                         "" if ours is None or ours.ci_low is None else round(ours.ci_low * c.scale, 4),
                         "" if ours is None or ours.ci_high is None else round(ours.ci_high * c.scale, 4),
                         c.verdict])
    return buf.getvalue()
