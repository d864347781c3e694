"""``hint-eval leaderboard``: score every entry of a submissions folder and rank them with honest uncertainty.

An *entry* is a subfolder holding exactly one predictions file (``.parquet``, ``.csv`` or
``.csv.gz``) and a ``meta.json``. Entries are scored against one dataset version; an entry
whose meta.json names another version, or that fails validation, is *rejected* and listed
with the reason. The others are ranked by reference-condition accuracy (spatial 3 m with
temporal 5 s, sigma 0). Each entry is compared with the one ranked directly above it by a
paired bootstrap over test episodes (the same resampled episodes for both, seeded): when the
95 % interval of the accuracy difference includes 0 the two are *not separable* and share a
rank (shown as ``=2``). The chain rule means a run of pairwise-inseparable entries shares one
rank even when its first and last members alone would separate; docs/leaderboard.md says so.

Every metric has a declared direction (:data:`METRICS`), used for sorting and for the page.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pandas as pd

from hint_data.release import open_release
from hint_eval.errors import EvalError, ReportError
from hint_eval.report.data import (
    NOISE_LEVELS,
    REFERENCE_NOISE,
    Estimate,
    Summary,
    check_summary,
    normalise_device,
    notes_from_rows,
)
from hint_eval.report.meta import latency_source, meta_from_json
from hint_eval.report.tables import ModelMeta
from hint_eval.scoring.bootstrap import percentile_interval, resample_counts
from hint_eval.submission.reading import META_NAME, SUFFIXES
from hint_eval.submission.testset import REFERENCE_CONDITION

DROP_NOISE: float = NOISE_LEVELS[-1]
DEFAULT_BOOTSTRAP = 1000


@dataclass(frozen=True)
class LeaderboardMetric:
    """A leaderboard column: where its number comes from and which direction is better."""

    key: str
    header: str
    direction: Literal["higher", "lower"]
    unit: str
    scale: float
    digits: int
    description: str


METRICS: tuple[LeaderboardMetric, ...] = (
    LeaderboardMetric("accuracy", "Accuracy (%)", "higher", "%", 100.0, 1,
                      "accuracy at the reference condition (3 m and 5 s snapshots, sigma 0); the ranking metric"),
    LeaderboardMetric("f1", "F1 (%)", "higher", "%", 100.0, 1,
                      "macro F1 at the reference condition"),
    LeaderboardMetric("mtcp_3m", "MTCP 3 m (s)", "lower", "s", 1.0, 2,
                      "mean time to correct prediction after the 3 m spatial trigger, sigma 0, censored delays "
                      "included"),
    LeaderboardMetric("noise_drop", f"Noise drop sigma {DROP_NOISE:g} (pp)", "lower", "pp", 100.0, 1,
                      f"reference accuracy at sigma 0 minus reference accuracy at sigma {DROP_NOISE:g}"),
    LeaderboardMetric("latency_cpu_ms", "Latency CPU (ms)", "lower", "ms", 1.0, 3,
                      "mean per-frame forward time on CPU, measured by 'hint-eval run' or self-reported"),
)
METRIC_BY_KEY: dict[str, LeaderboardMetric] = {m.key: m for m in METRICS}

Status = Literal["ranked", "unranked", "rejected"]


@dataclass
class Entry:
    """One subfolder of the submissions folder and what became of it."""

    folder: Path
    predictions: Path | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    status: Status = "ranked"
    reason: str = ""
    results: Any = None
    label: str = ""
    """Overrides the shown name when two entries' meta.json name the same model."""

    @property
    def name(self) -> str:
        """The name shown on the board: meta.json ``model`` (or the folder name)."""
        return self.label or str(self.meta.get("model") or self.folder.name)

    def reject(self, reason: str) -> Entry:
        """Mark the entry rejected with ``reason`` and return it."""
        self.status, self.reason = "rejected", reason
        return self


@dataclass(frozen=True)
class PairedComparison:
    """Paired bootstrap of the accuracy difference (entry above minus this entry) over episodes."""

    diff: float
    ci_low: float
    ci_high: float
    p_not_better: float
    """Share of resamples in which the entry above is not more accurate."""

    @property
    def separable(self) -> bool:
        """True when the whole 95 % interval of the difference lies above 0."""
        return self.ci_low > 0


@dataclass
class Standing:
    """A scored entry's place on the board."""

    entry: Entry
    scores: dict[str, Estimate | None]
    meta: ModelMeta
    rank: int | None = None
    shared: bool = False
    vs_above: PairedComparison | None = None
    latency_source: str = ""


@dataclass
class Leaderboard:
    """The ranked standings (best first), then unranked ones, plus rejected entries."""

    data: str
    standings: list[Standing]
    rejected: list[Entry]
    bootstrap: int
    seed: int
    stamp: dict[str, str] = field(default_factory=dict)
    """What the board was made with: toolkit version, dataset version and config digest, bootstrap, seed."""

    @property
    def summary(self) -> pd.DataFrame:
        """Every scored entry's long-form summary rows, one ``model`` per entry."""
        frames = [s.entry.results.summary for s in self.standings]
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()

    def summary_table(self) -> Summary:
        """:attr:`summary` as a :class:`Summary`, with each entry's notes (why a value is missing, sources)."""
        notes: dict[tuple, str] = {}
        sources: dict[tuple[str, str], str] = {}
        for s in self.standings:
            details = getattr(s.entry.results, "details", None)
            if isinstance(details, pd.DataFrame) and "note" in details.columns:
                n, src = notes_from_rows(details.to_dict(orient="records"), default_model=s.entry.name)
                notes.update(n)
                sources.update(src)
        return Summary(check_summary(self.summary, source="leaderboard summary"), notes, sources)


# ---- entries -------------------------------------------------------------------------------------------------------
def _predictions_in(folder: Path) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.is_file() and p.name.lower().endswith(SUFFIXES))


def discover_entries(submissions_dir: str | Path) -> list[Entry]:
    """Every subfolder of ``submissions_dir`` as an :class:`Entry`; structural problems mark it rejected."""
    root = Path(submissions_dir)
    if not root.is_dir():
        raise ReportError(
            f"submissions folder {root} does not exist. Expected a folder with one subfolder per entry, each "
            f"holding a predictions file ({', '.join(SUFFIXES)}) and {META_NAME}. Check the path; "
            "'hint-eval run' writes the reference entries under submissions/<version>/<model>/."
        )
    folders = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    if not folders:
        raise ReportError(
            f"submissions folder {root} has no entry subfolders. Expected one subfolder per entry with a "
            f"predictions file ({', '.join(SUFFIXES)}) and {META_NAME}. Put each submission in its own folder."
        )
    entries = []
    for folder in folders:
        entry = Entry(folder)
        entries.append(entry)
        found = _predictions_in(folder)
        if not found:
            entry.reject(f"no predictions file: expected one {' / '.join(SUFFIXES)} file in {folder.name}/")
            continue
        if len(found) > 1:
            entry.reject(f"{len(found)} predictions files ({', '.join(p.name for p in found)}): expected exactly "
                         "one, so it is clear which one is scored")
            continue
        entry.predictions = found[0]
        meta_path = folder / META_NAME
        if not meta_path.is_file():
            entry.reject(f"no {META_NAME}: the leaderboard needs the entry's metadata (model, modality, "
                         "dataset_version; see schemas/submission-meta.schema.json)")
            continue
        try:
            document = json.loads(meta_path.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            entry.reject(f"{META_NAME} is not valid JSON ({exc})")
            continue
        if not isinstance(document, dict):
            entry.reject(f"{META_NAME} is not a JSON object")
            continue
        entry.meta = document
    counts = pd.Series([e.name for e in entries]).value_counts()
    for entry in entries:
        if counts[entry.name] > 1:  # same model twice: tell them apart by folder, so no scores merge
            entry.label = f"{entry.name} ({entry.folder.name})"
    return entries


def _first_lines(message: str, limit: int = 4) -> str:
    lines = [line.strip() for line in str(message).splitlines() if line.strip()]
    shown = " ".join(lines[:limit])
    return shown + (f" (+{len(lines) - limit} more lines)" if len(lines) > limit else "")


Scorer = Callable[..., Any]


def _default_scorer() -> Scorer:
    import hint_eval

    return hint_eval.score  # the public scoring API (hint_eval.scoring.score)


def score_entries(entries: Sequence[Entry], data: str | Path, bootstrap: int = DEFAULT_BOOTSTRAP, seed: int = 0,
                  scorer: Scorer | None = None, progress: Callable[[str], None] | None = None) -> list[Entry]:
    """Score every entry that is not already rejected; a wrong dataset version or a failed check rejects it."""
    scorer = scorer or _default_scorer()
    version = open_release(data).version
    for entry in entries:
        if entry.status == "rejected":
            continue
        named = entry.meta.get("dataset_version")
        if named is not None and str(named) != version:
            entry.reject(f"meta.json names dataset version {named!r}; this leaderboard scores against {version!r}. "
                         f"Resubmit predictions made on {version}")
            continue
        if progress:
            progress(entry.folder.name)
        try:
            entry.results = scorer(entry.predictions, data=data, meta=entry.folder / META_NAME,
                                   bootstrap=bootstrap, seed=seed, model=entry.name)
        except EvalError as exc:
            message = str(exc).replace(f"{entry.folder.parent}/", "")  # paths relative to the submissions folder
            entry.reject(f"failed validation or scoring: {_first_lines(message)}")
    return entries


# ---- scores and ranking --------------------------------------------------------------------------------------------
def _scores(summary: Summary, model: str, meta_doc: Mapping[str, Any]) -> tuple[dict[str, Estimate | None], str]:
    drop = summary.reference(model, "accuracy_drop", DROP_NOISE)
    if drop is None:
        a0, a1 = summary.reference(model, "accuracy"), summary.reference(model, "accuracy", DROP_NOISE)
        drop = None if a0 is None or a1 is None else Estimate(a0.value - a1.value)
    latency, source = None, ""
    for item in meta_doc.get("latency", []) or []:
        if isinstance(item, Mapping) and normalise_device(item.get("device")).startswith("cpu") and "mean_ms" in item:
            latency, source = Estimate(float(item["mean_ms"])), latency_source(item.get("measured_by"))
            break
    if latency is None and (measured := summary.latency(model, "cpu")) is not None:
        latency, source = measured, "measured"
    scores = {
        "accuracy": summary.reference(model, "accuracy"),
        "f1": summary.reference(model, "f1"),
        "mtcp_3m": summary.get(model, "mtcp", "spatial", 3, REFERENCE_NOISE),
        "noise_drop": drop,
        "latency_cpu_ms": latency,
    }
    return scores, source


def reference_correct(snapshot_predictions: pd.DataFrame) -> pd.DataFrame:
    """Per episode: correct and total reference-condition snapshots at sigma 0 (columns ``correct``, ``n``)."""
    ref = reference_rows(snapshot_predictions)
    grouped = ref.groupby(ref["episode_id"].astype(str))["correct"]
    return pd.DataFrame({"correct": grouped.sum().astype(float), "n": grouped.size().astype(float)})


PAIRED_CELL = "leaderboard/reference"
"""Name that seeds the paired resamples (with ``seed``), as hint_eval.scoring.bootstrap seeds its cells."""


def bootstrap_weights(n_episodes: int, resamples: int, seed: int) -> np.ndarray:
    """(resamples, n_episodes) multiplicities of episodes drawn with replacement, seeded."""
    return resample_counts(n_episodes, resamples, seed, PAIRED_CELL).astype(float)


def paired_bootstrap(above: pd.DataFrame, below: pd.DataFrame, weights: np.ndarray,
                     episodes: Sequence[str]) -> PairedComparison:
    """Accuracy difference (above minus below) with a 95 % percentile interval over the same episode resamples.

    ``above`` and ``below`` are :func:`reference_correct` tables; ``weights`` rows are resamples
    of ``episodes`` (an episode an entry has no snapshot in counts 0 of 0 for it).
    """
    def acc(table: pd.DataFrame) -> tuple[float, np.ndarray]:
        t = table.reindex(list(episodes)).fillna(0.0)
        c, n = t["correct"].to_numpy(), t["n"].to_numpy()
        with np.errstate(invalid="ignore", divide="ignore"):
            boot = (weights @ c) / (weights @ n)
        return float(c.sum() / n.sum()), boot

    a, a_boot = acc(above)
    b, b_boot = acc(below)
    diff = a_boot - b_boot
    low, high = percentile_interval(diff[:, None])
    finite = diff[np.isfinite(diff)]
    return PairedComparison(a - b, float(low[0]), float(high[0]),
                            float(np.mean(finite <= 0)) if finite.size else math.nan)


def rank_entries(entries: Sequence[Entry], data: str, bootstrap: int = DEFAULT_BOOTSTRAP,
                 seed: int = 0) -> Leaderboard:
    """Rank scored entries by reference accuracy; entries not separable from the one above share its rank."""
    standings: list[Standing] = []
    unranked: list[Standing] = []
    for entry in entries:
        if entry.status == "rejected" or entry.results is None:
            continue
        summary = Summary(check_summary(entry.results.summary, source=entry.folder.name))
        scores, source = _scores(summary, entry.name, entry.meta)
        standing = Standing(entry, scores, meta_from_json(entry.meta) if entry.meta else ModelMeta(),
                            latency_source=source)
        if scores["accuracy"] is None:
            entry.status = "unranked"
            entry.reason = ("no sigma-0 reference accuracy (the submission leaves out noise 0), so it cannot be "
                            "ranked; its other numbers are shown")
            unranked.append(standing)
        else:
            standings.append(standing)
    standings.sort(key=lambda s: (-s.scores["accuracy"].value, s.entry.name))  # type: ignore[union-attr]
    if standings:
        tables = [reference_correct(s.entry.results.snapshot_predictions) for s in standings]
        episodes = sorted(set().union(*(t.index for t in tables)))
        weights = bootstrap_weights(len(episodes), bootstrap, seed) if episodes else np.zeros((0, 0))
        rank = 1
        standings[0].rank = 1
        for i in range(1, len(standings)):
            cmp = paired_bootstrap(tables[i - 1], tables[i], weights, episodes) if episodes else None
            standings[i].vs_above = cmp
            if cmp is not None and cmp.separable:
                rank = i + 1
            else:
                standings[i].shared = True
                standings[i - 1].shared = True
            standings[i].rank = rank
    rejected = [e for e in entries if e.status == "rejected"]
    from hint_eval.scoring.results import toolkit_version

    stamp = {"toolkit_version": toolkit_version(), "dataset_version": str(data), "bootstrap": str(bootstrap),
             "seed": str(seed)}
    return Leaderboard(str(data), standings + unranked, rejected, bootstrap, seed, stamp)


def build_leaderboard(submissions_dir: str | Path, data: str | Path = "1.0", bootstrap: int = DEFAULT_BOOTSTRAP,
                      seed: int = 0, scorer: Scorer | None = None,
                      progress: Callable[[str], None] | None = None) -> Leaderboard:
    """Discover, score and rank the entries of ``submissions_dir`` against dataset ``data``."""
    entries = discover_entries(submissions_dir)
    release = open_release(data)
    if release.public:
        raise ReportError(
            f"release {release.root} is a public export (no labels), so entries cannot be scored against it. "
            f"Expected the full release of version {release.version}: the leaderboard host keeps the labels "
            f"hidden from submitters but needs them itself. Run 'hint-data get {release.version}' on the host."
        )
    score_entries(entries, data, bootstrap=bootstrap, seed=seed, scorer=scorer, progress=progress)
    board = rank_entries(entries, release.version, bootstrap=bootstrap, seed=seed)
    board.stamp["dataset_config_digest"] = str(release.manifest.get("config_digest", ""))
    return board


def confusions(board: Leaderboard) -> dict[str, np.ndarray]:
    """Reference-condition (sigma 0) confusion matrix of every scored entry that has sigma-0 predictions."""
    out = {}
    for s in board.standings:
        if reference_rows(s.entry.results.snapshot_predictions).empty:
            continue
        out[s.entry.name] = np.asarray(s.entry.results.confusion("reference", None, REFERENCE_NOISE))
    return out


def reference_rows(snapshot_predictions: pd.DataFrame) -> pd.DataFrame:
    """The reference-condition snapshot rows at sigma 0."""
    sp = snapshot_predictions
    cond = np.zeros(len(sp), bool)
    for ttype, tval in REFERENCE_CONDITION:
        cond |= (sp["trigger_type"].astype(str) == ttype).to_numpy() & np.isclose(
            sp["trigger_value"].astype(float), tval)
    return sp.loc[cond & np.isclose(sp["noise"].astype(float), REFERENCE_NOISE)]
