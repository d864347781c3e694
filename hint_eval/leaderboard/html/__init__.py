"""The static leaderboard page: one self-contained ``index.html`` (no server, no external requests).

:func:`render_page` fills ``page.html`` (inline CSS and a small sorting script) with the table
rows, the rejected entries, the ranking rules and the report figures as base64 PNG ``data:``
URIs. A Content-Security-Policy ``default-src 'none'`` meta tag makes the browser refuse any
request the page might try to make. Every value from a submission is HTML-escaped.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Mapping, Sequence
from importlib import resources

from hint_eval.leaderboard.labels import rank_label, stamp_text
from hint_eval.leaderboard.ranking import Leaderboard, LeaderboardMetric, Standing
from hint_eval.report.data import Estimate
from hint_eval.report.tables import MODALITY_NAMES, format_number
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
}


def _template() -> str:
    return resources.files("hint_eval.leaderboard.html").joinpath("page.html").read_text(encoding="utf-8")


def _e(text: object) -> str:
    return html.escape(str(text), quote=True)


def _score_cell(est: Estimate | None, metric: LeaderboardMetric, suffix: str = "") -> str:
    if est is None:
        return '<td class="num" data-sort="">n/a</td>'
    value = est.value * metric.scale
    text = _e(format_number(value, metric.digits))
    if est.has_interval:
        lo = format_number(est.ci_low * metric.scale, metric.digits)  # type: ignore[operator]
        hi = format_number(est.ci_high * metric.scale, metric.digits)  # type: ignore[operator]
        text += f' <span class="ci">[{_e(lo)}, {_e(hi)}]</span>'
    return f'<td class="num" data-sort="{value!r}">{text}{suffix}</td>'


def _head(key: str, label: str, direction: str, title: str) -> str:
    """A sortable header; ``direction`` is ``higher``/``lower`` for a metric, ``text`` for other columns."""
    words = {"higher": "&uarr; higher is better", "lower": "&darr; lower is better"}.get(direction, "&nbsp;")
    return (f'<th class="sortable" data-key="{_e(key)}" data-direction="{_e(direction)}" title="{_e(title)}">'
            f'{_e(label)}<span class="dir">{words}</span></th>')


def _row(s: Standing, metrics: Sequence[LeaderboardMetric]) -> str:
    classes = ["entry"] + (["shared"] if s.shared else []) + (["unranked"] if s.rank is None else [])
    rank_sort = "" if s.rank is None else str(s.rank)
    cells = [f'<td class="rank" data-sort="{rank_sort}">{_e(rank_label(s))}</td>',
             f'<td data-sort="{_e(s.entry.name.lower())}"><strong>{_e(s.entry.name)}</strong></td>']
    for m in metrics:
        suffix = ""
        if m.key == "latency_cpu_ms" and s.latency_source and s.scores[m.key] is not None:
            suffix = f' <span class="tag {_e(s.latency_source)}">{_e(s.latency_source)}</span>'
        cells.append(_score_cell(s.scores[m.key], m, suffix))
    cmp = s.vs_above
    if cmp is None:
        cells.append('<td data-sort="">&ndash;</td>')
    else:
        verdict = ('<span class="sep-yes">separable</span>' if cmp.separable
                   else '<span class="sep-no">not separable</span>')
        cells.append(f'<td class="num" data-sort="{100 * cmp.diff!r}">+{100 * cmp.diff:.1f} pp '
                     f'<span class="ci">[{100 * cmp.ci_low:.1f}, {100 * cmp.ci_high:.1f}]</span><br>{verdict}</td>')
    meta = s.meta
    modality = MODALITY_NAMES.get(meta.modality, meta.modality)
    cells.append(f'<td data-sort="{_e(modality.lower())}">{_e(modality)}</td>')
    cells.append(f'<td class="num" data-sort="{"" if meta.parameters is None else meta.parameters}">'
                 f'{"" if meta.parameters is None else f"{meta.parameters:,}"}</td>')
    cells.append(f'<td data-sort="{_e(meta.hardware.lower())}">{_e(meta.hardware)}</td>')
    url = meta.code_url if meta.code_url.startswith(("https://", "http://")) else ""  # no javascript: links
    link = f'<a href="{_e(url)}" rel="noopener noreferrer">code</a>' if url else ""
    cells.append(f'<td data-sort="{_e(url)}">{link}</td>')
    return f'<tr class="{" ".join(classes)}" data-model="{_e(s.entry.name)}">' + "".join(cells) + "</tr>"


def render_page(board: Leaderboard, figures: Mapping[str, bytes] | None = None) -> str:
    """The complete, self-contained ``index.html`` for ``board``."""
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
    rows = "\n".join(_row(s, metrics) for s in board.standings)
    unranked = [s for s in board.standings if s.rank is None]
    unranked_html = ""
    if unranked:
        unranked_html = "<p>Unranked: " + "; ".join(f"{_e(s.entry.name)}: {_e(s.entry.reason)}" for s in unranked) \
            + ".</p>"
    if board.rejected:
        rejected = ('<table id="rejected"><thead><tr><th>Folder</th><th>Model</th><th>Reason</th></tr></thead><tbody>'
                    + "".join(f'<tr class="rejected"><td>{_e(e.folder.name)}</td><td>{_e(e.name)}</td>'
                              f"<td>{_e(e.reason)}</td></tr>" for e in board.rejected)
                    + "</tbody></table>")
    else:
        rejected = "<p>None.</p>"
    rules = [f"<li><strong>{_e(m.header)}</strong> ({'higher' if m.direction == 'higher' else 'lower'} is better): "
             f"{_e(m.description)}.</li>" for m in metrics]
    rules += ["<li>Intervals: 95 % bootstrap over test episodes (snapshots of one episode move together).</li>",
              f"<li>Separability: paired bootstrap of the {_e(ranked_by)} difference with the entry ranked directly "
              "above, "
              f"{board.bootstrap} resamples of the same episodes for both, seed {board.seed}; not separable "
              f"(interval includes 0) means a shared rank.</li>",
              "<li>Latency: <span class=\"tag measured\">measured</span> by 'hint-eval run' or "
              "<span class=\"tag self-reported\">self-reported</span> in meta.json; other hardware is not "
              "comparable.</li>",
              "<li>Rejected: entries without exactly one predictions file and a valid meta.json, entries whose "
              "meta.json names another dataset version, and entries that fail validation.</li>"]
    figs = []
    for name, png in (figures or {}).items():
        data = base64.b64encode(png).decode("ascii")
        caption = FIGURE_CAPTIONS.get(name, name)
        figs.append(f'<figure><img alt="{_e(caption)}" src="data:image/png;base64,{data}">'
                    f"<figcaption>{_e(caption)}</figcaption></figure>")
    lede = (f"Dataset version {board.data}. {len([s for s in board.standings if s.rank is not None])} ranked, "
            f"{len(unranked)} unranked and {len(board.rejected)} rejected entries. Ranked by "
            f"{board.ranking.words}; every score shows its 95 % interval.")
    made_with = stamp_text(board) or f"hint-bench {package_version()}"
    replacements = {
        "@TITLE@": _e(f"HINT-Bench leaderboard (dataset {board.data})"),
        "@LEDE@": _e(lede),
        "@HEAD@": "".join(head),
        "@ROWS@": rows,
        "@UNRANKED@": unranked_html,
        "@REJECTED@": rejected,
        "@RULES@": "\n".join(rules),
        "@FIGURES@": "\n".join(figs) or "<p>No figures (no scored entries).</p>",
        "@FOOTER@": _e(f"Generated by hint-eval leaderboard ({made_with}). "
                       "Static page: everything is inlined, it makes no network requests."),
    }
    # one pass over the template, so text from a submission can never be read as a marker
    return re.sub(r"@[A-Z]+@", lambda m: replacements.get(m.group(0), m.group(0)), _template())
