"""The report's figures (matplotlib, Agg backend, PNG bytes).

Each function draws one figure from a :class:`~hint_eval.report.data.Summary` and returns PNG
bytes, so the report writes them to files and the leaderboard page inlines them as base64.
Missing points are gaps in a curve, never zeros; intervals are shaded bands (or error bars on
the noise axis).
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from hint_eval.report.data import (
    LAYOUT,
    NOISE_LEVELS,
    REFERENCE_NOISE,
    SPATIAL,
    TEMPORAL,
    Estimate,
    Summary,
)
from hint_eval.report.decision import RULES, rule_estimates

LABELS: tuple[str, ...] = tuple(LAYOUT["labels"])
AXIS = {"spatial": ("distance to the robot at the trigger (m)", SPATIAL),
        "temporal": ("elapsed time at the trigger (s)", TEMPORAL)}
DPI = 110


def _colour(i: int) -> tuple[float, ...]:
    return plt.get_cmap("tab10")(i % 10)


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


def _series(estimates: Sequence[Estimate | None], scale: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    value = np.array([np.nan if e is None else e.value * scale for e in estimates])
    low = np.array([np.nan if e is None or e.ci_low is None else e.ci_low * scale for e in estimates])
    high = np.array([np.nan if e is None or e.ci_high is None else e.ci_high * scale for e in estimates])
    return value, low, high


def _band(ax, x, estimates: Sequence[Estimate | None], scale: float, label: str, colour) -> bool:
    value, low, high = _series(estimates, scale)
    if np.isnan(value).all():
        return False
    ax.plot(x, value, marker="o", color=colour, label=label, linewidth=1.8)
    ax.fill_between(x, low, high, color=colour, alpha=0.15, linewidth=0)
    return True


def _legend_or_note(ax, drawn: bool) -> None:
    if drawn:
        ax.legend(fontsize=8, frameon=False)
    else:
        ax.text(0.5, 0.5, "no values in the summary", ha="center", va="center", transform=ax.transAxes)


def accuracy_vs_trigger(summary: Summary, trigger_type: str, noise: float = REFERENCE_NOISE) -> bytes:
    """Accuracy (%) against trigger distance or elapsed time, one curve per model with its 95 % band; the legend
    gives each model's accuracy_auc."""
    xlabel, values = AXIS[trigger_type]
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    drawn = False
    for i, model in enumerate(summary.models()):
        ests = [summary.get(model, "accuracy", trigger_type, v, noise) for v in values]
        drawn |= _band(ax, list(values), ests, 100.0, auc_label(summary, model, trigger_type, noise), _colour(i))
    ax.set_xlabel(xlabel)
    ax.set_ylabel("accuracy (%)")
    ax.set_xticks(list(values))
    ax.set_ylim(0, 100)
    ax.axhline(100 / 3, color="grey", linestyle=":", linewidth=1)
    ax.set_title(f"Accuracy versus {'distance' if trigger_type == 'spatial' else 'elapsed time'} "
                 f"(sigma = {noise:g}; 95 % bands; dotted: chance)", fontsize=10)
    ax.grid(alpha=0.3)
    _legend_or_note(ax, drawn)
    return _png(fig)


def accuracy_with_ceiling(summary: Summary, bounds: Mapping[str, Sequence[Estimate | None]],
                          trigger_type: str = "spatial", noise: float = REFERENCE_NOISE) -> bytes:
    """:func:`accuracy_vs_trigger` with the audit's curves drawn in: ``bounds`` maps a name (``"latent ceiling"``,
    a probe's label) to its accuracy at each trigger value (:func:`hint_eval.report.ceiling.ceiling_series`).

    The latent ceiling is a black dashed line with its 95 % band; the probes are grey lines, one dash
    pattern each, with no band (they are reference points, not bounds)."""
    xlabel, values = AXIS[trigger_type]
    fig, ax = plt.subplots(figsize=(6.8, 4.2))
    drawn = False
    for i, model in enumerate(summary.models()):
        ests = [summary.get(model, "accuracy", trigger_type, v, noise) for v in values]
        drawn |= _band(ax, list(values), ests, 100.0, model, _colour(i))
    dashes = iter([(4, 2), (1, 1), (6, 2, 1, 2), (2, 3)])
    for name, ests in bounds.items():
        value, low, high = _series(ests, 100.0)
        if np.isnan(value).all():
            continue
        if name == "latent ceiling":
            ax.plot(values, value, color="black", linestyle="--", linewidth=2.0, marker="s", label=name)
            ax.fill_between(values, low, high, color="black", alpha=0.08, linewidth=0)
        else:
            ax.plot(values, value, color="grey", dashes=next(dashes, (3, 3)), linewidth=1.4, marker=".", label=name)
        drawn = True
    ax.set_xlabel(xlabel)
    ax.set_ylabel("accuracy (%)")
    ax.set_xticks(list(values))
    ax.set_ylim(0, 100)
    ax.axhline(100 / 3, color="grey", linestyle=":", linewidth=1)
    ceiling = "the latent ceiling (dashed, band: 95 %) and the audit's probes" if "latent ceiling" in bounds else (
        "the audit's probes (no ceiling measured for this release)")
    ax.set_title(f"Accuracy versus {'distance' if trigger_type == 'spatial' else 'elapsed time'} with\n{ceiling}"
                 f" (sigma = {noise:g})", fontsize=10)
    ax.grid(alpha=0.3)
    _legend_or_note(ax, drawn)
    return _png(fig)


def auc_label(summary: Summary, model: str, trigger_type: str, noise: float = REFERENCE_NOISE) -> str:
    """Legend entry of an accuracy curve: the model and its accuracy_auc (%) with the interval, when known."""
    auc = summary.get(model, "accuracy_auc", trigger_type, None, noise)
    if auc is None:
        return f"{model} (AUC n/a)"
    text = f"{model} (AUC {100 * auc.value:.1f}"
    if auc.has_interval:
        text += f" [{100 * auc.ci_low:.1f}, {100 * auc.ci_high:.1f}]"  # type: ignore[operator]
    return text + ")"


def reliability_diagrams(summary: Summary, noise: float = REFERENCE_NOISE) -> bytes | None:
    """One reliability diagram per model (reference condition at ``noise``): accuracy against mean top
    probability in the 15 ECE bins, bar widths = bins, counts on the bars, ECE in the title; None without bins."""
    key = f"{noise:g}"
    models = [m for m in summary.models() if key in summary.reliability.get(m, {})]
    if not models:
        return None
    cols = min(3, len(models))
    rows = int(np.ceil(len(models) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.5 * rows), squeeze=False)
    for k, ax in enumerate(axes.flat):
        if k >= len(models):
            ax.axis("off")
            continue
        model = models[k]
        bins = summary.reliability[model][key]
        low, high = np.array(bins["low"], float), np.array(bins["high"], float)
        acc = np.array([np.nan if a is None else a for a in bins["accuracy"]], float)
        conf = np.array([np.nan if c is None else c for c in bins["confidence"]], float)
        filled = np.isfinite(acc)
        ax.bar(low[filled], acc[filled], width=(high - low)[filled], align="edge", color=_colour(k), alpha=0.75,
               edgecolor="black", linewidth=0.5, label="accuracy in bin")
        ax.plot(conf[filled], acc[filled], "k.", markersize=4, label="(mean confidence, accuracy)")
        ax.plot([0, 1], [0, 1], color="grey", linestyle="--", linewidth=1, label="perfect calibration")
        for x, w, a, n in zip(low[filled], (high - low)[filled], acc[filled],
                              np.array(bins["count"])[filled], strict=True):
            ax.text(x + w / 2, min(a + 0.02, 0.97), str(int(n)), ha="center", fontsize=6)
        ece = summary.reference(model, "ece", noise)
        ax.set_title(f"{model}: ECE {'n/a' if ece is None else f'{100 * ece.value:.1f} %'}", fontsize=10)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.set_xlabel("top probability (confidence)", fontsize=8)
        ax.set_ylabel("accuracy", fontsize=8)
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=6, frameon=False, loc="upper left")
    fig.suptitle(f"Reliability at the reference condition (3 m and 5 s, sigma = {noise:g}); numbers: snapshots "
                 "per bin", fontsize=10)
    fig.tight_layout()
    return _png(fig)


def mtcp_curves(summary: Summary, noise: float = REFERENCE_NOISE) -> bytes:
    """MTCP (s) at each spatial and temporal trigger, one curve per model with its 95 % band."""
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.0), sharey=True)
    for ax, trigger_type in zip(axes, ("spatial", "temporal"), strict=True):
        xlabel, values = AXIS[trigger_type]
        drawn = False
        for i, model in enumerate(summary.models()):
            ests = [summary.get(model, "mtcp", trigger_type, v, noise) for v in values]
            drawn |= _band(ax, list(values), ests, 1.0, model, _colour(i))
        ax.set_xlabel(xlabel)
        ax.set_xticks(list(values))
        ax.set_title(f"{trigger_type} triggers", fontsize=10)
        ax.grid(alpha=0.3)
        _legend_or_note(ax, drawn)
    axes[0].set_ylabel("MTCP (s), lower is better")
    axes[0].set_ylim(bottom=0)
    fig.suptitle(f"Mean time to correct prediction (sigma = {noise:g}; censored delays included; 95 % bands)",
                 fontsize=10)
    return _png(fig)


def accuracy_vs_noise(summary: Summary) -> bytes:
    """Reference-condition accuracy (%) at each noise sigma, one line per model with 95 % error bars."""
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    drawn = False
    models = summary.models()
    width = 0.004
    for i, model in enumerate(models):
        value, low, high = _series([summary.reference(model, "accuracy", s) for s in NOISE_LEVELS], 100.0)
        if np.isnan(value).all():
            continue
        x = np.array(NOISE_LEVELS) + (i - (len(models) - 1) / 2) * width  # dodge so bars do not overlap
        err = np.vstack([value - low, high - value])
        # a percentile interval can, rarely, exclude its point estimate: clip rather than fail
        err = np.clip(np.where(np.isnan(err), 0.0, err), 0.0, None)
        ax.errorbar(x, value, yerr=err, marker="o", capsize=3, color=_colour(i), label=model, linewidth=1.5)
        drawn = True
    ax.set_xlabel("noise sigma (m)")
    ax.set_ylabel("accuracy at the reference condition (%)")
    ax.set_xticks(list(NOISE_LEVELS))
    ax.set_ylim(0, 100)
    ax.set_title("Accuracy versus noise (3 m and 5 s triggers; 95 % intervals)", fontsize=10)
    ax.grid(alpha=0.3)
    _legend_or_note(ax, drawn)
    return _png(fig)


def pareto_points(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the non-dominated (earliness, accuracy) points, by earliness descending: the Pareto front.

    A point is dominated when another is at least as early and at least as accurate, and better in
    one of the two; of equal points the first is kept.
    """
    order = sorted(range(len(points)), key=lambda i: (-points[i][0], -points[i][1], i))
    front, best = [], -np.inf
    for i in order:
        if points[i][1] > best:
            front.append(i)
            best = points[i][1]
    return front


def commitment_pareto(summary: Summary, noise: float = REFERENCE_NOISE) -> bytes | None:
    """Accuracy against earliness of each model's commitment rules (the plain rule and every tau), with 95 % error
    bars; each model's Pareto front joined by a line. None when no model has commitment rows."""
    fig, ax = plt.subplots(figsize=(6.8, 4.6))
    drawn = False
    for i, model in enumerate(summary.models()):
        found = [(label, rule_estimates(summary, model, suffix, noise)) for label, suffix in RULES[:-1]]
        found = [(label, acc, early) for label, (acc, early, _) in found if acc is not None and early is not None]
        if not found:
            continue
        drawn = True
        colour = _colour(i)
        x = np.array([100 * e.value for _, _, e in found])
        y = np.array([100 * a.value for _, a, _ in found])
        xerr = np.array([_err(e) for _, _, e in found]).T * 100
        yerr = np.array([_err(a) for _, a, _ in found]).T * 100
        front = pareto_points(list(zip(x, y, strict=True)))
        ax.errorbar(x, y, xerr=xerr, yerr=yerr, fmt="none", ecolor=colour, alpha=0.35, linewidth=1)
        dominated = [k for k in range(len(found)) if k not in front]
        ax.scatter(x[front], y[front], color=colour, s=28, zorder=3, label=model)
        ax.scatter(x[dominated], y[dominated], facecolors="none", edgecolors=colour, s=28, zorder=3)
        ax.plot(x[front], y[front], color=colour, linewidth=1.4)
        for k, (label, _, _) in enumerate(found):
            ax.annotate(label.replace("5 equal", "eq"), (x[k], y[k]), textcoords="offset points", xytext=(4, 3),
                        fontsize=6, color=colour)
    if not drawn:
        plt.close(fig)
        return None
    ax.axhline(100 / 3, color="grey", linestyle=":", linewidth=1)
    ax.set_xlim(-2, 102)
    ax.set_ylim(0, 102)
    ax.set_xlabel("commit earliness (%): 1 - t / 10 s, higher is earlier")
    ax.set_ylabel("commit accuracy (%)")
    ax.set_title(f"Commitment: accuracy against earliness per rule (sigma = {noise:g}; filled: Pareto front, "
                 "hollow: dominated; dotted: chance)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, frameon=False, loc="lower left")
    return _png(fig)


def _err(est: Estimate) -> tuple[float, float]:
    """Error-bar lengths (below, above) of an estimate's interval; 0 without one (or when it excludes the point)."""
    if not est.has_interval:
        return 0.0, 0.0
    return max(est.value - est.ci_low, 0.0), max(est.ci_high - est.value, 0.0)  # type: ignore[operator]


def confusion_matrices(confusions: Mapping[str, np.ndarray]) -> bytes:
    """One confusion matrix per model (rows: true class, columns: predicted), counts and row percent."""
    names = list(confusions)
    cols = min(3, max(1, len(names)))
    rows = int(np.ceil(len(names) / cols)) if names else 1
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.4 * rows), squeeze=False)
    short = [label[:5] + "." for label in LABELS]
    for k, ax in enumerate(axes.flat):
        if k >= len(names):
            ax.axis("off")
            continue
        matrix = np.asarray(confusions[names[k]], dtype=float)
        totals = matrix.sum(axis=1, keepdims=True)
        share = np.divide(matrix, totals, out=np.zeros_like(matrix), where=totals > 0)
        ax.imshow(share, cmap="Blues", vmin=0, vmax=1)
        for (r, c), count in np.ndenumerate(matrix):
            ax.text(c, r, f"{int(count)}\n{100 * share[r, c]:.0f}%", ha="center", va="center", fontsize=8,
                    color="white" if share[r, c] > 0.6 else "black")
        ax.set_xticks(range(3), short, fontsize=8)
        ax.set_yticks(range(3), short, fontsize=8)
        ax.set_xlabel("predicted", fontsize=8)
        ax.set_ylabel("true", fontsize=8)
        ax.set_title(names[k], fontsize=10)
    fig.suptitle("Confusion at the reference condition (3 m and 5 s, sigma = 0)", fontsize=10)
    fig.tight_layout()
    return _png(fig)


def all_figures(summary: Summary, confusions: Mapping[str, np.ndarray] | None = None) -> dict[str, bytes]:
    """Every figure of the report: file name -> PNG bytes (the confusion figure only with ``confusions``)."""
    figures = {
        "accuracy_vs_distance.png": accuracy_vs_trigger(summary, "spatial"),
        "accuracy_vs_time.png": accuracy_vs_trigger(summary, "temporal"),
        "mtcp.png": mtcp_curves(summary),
        "accuracy_vs_noise.png": accuracy_vs_noise(summary),
    }
    if confusions:
        figures["confusion.png"] = confusion_matrices(confusions)
    reliability = reliability_diagrams(summary)
    if reliability is not None:
        figures["reliability.png"] = reliability
    pareto = commitment_pareto(summary)
    if pareto is not None:
        figures["commitment_pareto.png"] = pareto
    return figures
