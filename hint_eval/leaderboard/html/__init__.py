"""The static leaderboard page: one self-contained ``index.html`` (no server, no external requests).

:func:`render_page` fills ``page.html`` (inline CSS and a small sorting script) with the table
rows, the rejected entries, the ranking rules and the report figures as base64 PNG ``data:``
URIs. A Content-Security-Policy ``default-src 'none'`` meta tag makes the browser refuse any
request the page might try to make. The template is rendered with Jinja2 autoescaping, so every
value from a submission is HTML-escaped.
"""

from __future__ import annotations

import base64
import importlib.util
from collections.abc import Mapping, Sequence
from functools import cache
from importlib import resources
from typing import Any

import jinja2

from hint_eval.leaderboard.headroom import entry_headroom, format_headroom, headroom_sentence
from hint_eval.leaderboard.labels import rank_label, stamp_text
from hint_eval.leaderboard.ranking import Leaderboard, LeaderboardMetric, Standing
from hint_eval.report.data import Estimate
from hint_eval.report.tables import MODALITY_NAMES, format_number
from schemas.kit.extras import install_hint
from schemas.kit.version import package_version

FIGURE_CAPTIONS: dict[str, str] = {
    "accuracy_vs_distance.png": "Accuracy versus distance to the robot at the spatial triggers (95 % bands; "
    "accuracy AUC in the legend).",
    "accuracy_vs_time.png": "Accuracy versus elapsed time at the temporal triggers (95 % bands; accuracy AUC in "
    "the legend).",
    "mtcp.png": "Mean time to correct prediction at each trigger (lower is better).",
    "accuracy_vs_noise.png": "Reference accuracy versus noise sigma (95 % intervals).",
    "confusion.png": "Confusion matrices at the reference condition.",
    "reliability.png": "Reliability diagram per model at the reference condition (sigma 0).",
    "ceiling_vs_distance.png": "Accuracy versus distance with the audit's latent ceiling (dashed, 95 % band) and "
    "its probes (grey; none is a ceiling).",
}


@cache
def _template() -> jinja2.Template:
    """``page.html`` compiled once, with autoescaping: every value the page shows is HTML-escaped."""
    text = resources.files("hint_eval.leaderboard.html").joinpath("page.html").read_text(encoding="utf-8")
    env = jinja2.Environment(autoescape=True, undefined=jinja2.StrictUndefined, keep_trailing_newline=True)
    return env.from_string(text)


def _score(est: Estimate | None, metric: LeaderboardMetric, tag: str = "") -> dict[str, Any] | None:
    """One score cell: sort key, shown value, interval and an optional tag (latency source); None if missing."""
    if est is None:
        return None
    value = est.value * metric.scale
    ci = None
    if est.has_interval:
        ci = (format_number(est.ci_low * metric.scale, metric.digits),  # type: ignore[operator]
              format_number(est.ci_high * metric.scale, metric.digits))  # type: ignore[operator]
    return {"sort": repr(value), "text": format_number(value, metric.digits), "ci": ci, "tag": tag}


def _row(s: Standing, metrics: Sequence[LeaderboardMetric]) -> dict[str, Any]:
    classes = ["entry"] + (["shared"] if s.shared else []) + (["unranked"] if s.rank is None else [])
    scores = []
    for m in metrics:
        tag = s.latency_source if m.key == "latency_cpu_ms" and s.latency_source else ""
        scores.append(_score(s.scores[m.key], m, tag))
    cmp = s.vs_above
    vs = None if cmp is None else {"sort": repr(100 * cmp.diff), "diff": f"{100 * cmp.diff:.1f}",
                                   "lo": f"{100 * cmp.ci_low:.1f}", "hi": f"{100 * cmp.ci_high:.1f}",
                                   "separable": cmp.separable}
    meta = s.meta
    url = meta.code_url if meta.code_url.startswith(("https://", "http://")) else ""  # no javascript: links
    return {"classes": " ".join(classes), "model": s.entry.name, "rank": rank_label(s),
            "rank_sort": "" if s.rank is None else str(s.rank), "scores": scores, "vs": vs,
            "modality": MODALITY_NAMES.get(meta.modality, meta.modality),
            "parameters_sort": "" if meta.parameters is None else meta.parameters,
            "parameters_text": "" if meta.parameters is None else f"{meta.parameters:,}",
            "hardware": meta.hardware, "url": url}


def _head(key: str, label: str, direction: str, title: str) -> dict[str, str]:
    """A sortable header; ``direction`` is ``higher``/``lower`` for a metric, ``text`` for other columns."""
    return {"key": key, "label": label, "direction": direction, "title": title}


def _no_figures_reason(board: Leaderboard) -> str:
    """What the page says where its figures would be, when it has none."""
    if not board.standings:
        return "No figures (no scored entries)."
    if importlib.util.find_spec("matplotlib") is None:
        return f"No figures: they need matplotlib, the 'figures' extra ({install_hint('figures')})."
    return "No figures."


def render_page(board: Leaderboard, figures: Mapping[str, bytes] | None = None, no_figures: str | None = None) -> str:
    """The complete, self-contained ``index.html`` for ``board``; ``no_figures`` replaces the page's own
    sentence on why it has no figures, when it has none."""
    metrics = board.metrics
    ranked_by = metrics[0].header.split(" (")[0].lower()
    head = [_head("rank", "Rank", "text", f"rank by {ranked_by}; =n: shared (not separable)"),
            _head("model", "Model", "text", "model name from meta.json")]
    head += [_head(m.key, m.header, m.direction, m.description) for m in metrics]
    head += [_head("vs_above", "vs entry above", "text",
                   f"{ranked_by} of the entry above minus this one, paired bootstrap over episodes, 95 % interval"),
             _head("modality", "Modality", "text", "inputs the model uses"),
             _head("parameters", "Params", "text", "trainable parameters"),
             _head("hardware", "Hardware", "text", "where latency was measured"),
             _head("code", "Code", "text", "link to the entry's code")]
    unranked = [s for s in board.standings if s.rank is None]
    figs = [{"caption": FIGURE_CAPTIONS.get(name, name), "data": base64.b64encode(png).decode("ascii")}
            for name, png in (figures or {}).items()]
    lede = (f"Dataset version {board.data}. {len([s for s in board.standings if s.rank is not None])} ranked, "
            f"{len(unranked)} unranked and {len(board.rejected)} rejected entries. Ranked by "
            f"{board.ranking.words}; every score shows its 95 % interval.")
    made_with = stamp_text(board) or f"hint-bench {package_version()}"
    return _template().render(
        title=f"HINT-Bench leaderboard (dataset {board.data})", lede=lede, head=head,
        rows=[_row(s, metrics) for s in board.standings],
        unranked=[(s.entry.name, s.entry.reason) for s in unranked],
        rejected=[(e.folder.name, e.name, e.reason) for e in board.rejected],
        metrics=metrics, ranked_by=ranked_by, bootstrap=board.bootstrap, seed=board.seed, figures=figs,
        headroom_lede=headroom_sentence(board),
        headroom=[(s.entry.name, format_headroom(entry_headroom(board, s))) for s in board.standings]
        if board.audit.has_ceiling else [],
        no_figures=no_figures or _no_figures_reason(board),
        footer=f"Generated by hint-eval leaderboard ({made_with}). "
               "Static page: everything is inlined, it makes no network requests.",
    )
