"""Read the long-form summary CSV (docs/design.md section 7) and look numbers up in it.

The report, the leaderboard and the paper side-by-side all read scores through
:class:`Summary`, so the CSV's columns and conventions are interpreted in one place:
``trigger_value`` is empty on reference and latency rows, ``device`` is empty except on
latency rows, and a value that is missing stays missing (``None``), never 0.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

import schemas
from hint_eval.errors import ReportError
from hint_eval.scoring.results import slices_path
from hint_eval.scoring.slices import SLICE_COLUMNS

SUMMARY_COLUMNS: tuple[str, ...] = (
    "model", "trigger_type", "trigger_value", "noise", "device", "metric", "value", "ci_low", "ci_high", "n",
)
TRIGGER_TYPES: tuple[str, ...] = ("spatial", "temporal", "reference", "episode", "all")
PERCENT_METRICS: frozenset[str] = frozenset(
    {"accuracy", "precision", "recall", "f1", "accuracy_drop", "never_correct_rate", "stable_wrong_rate", "ece",
     "accuracy_auc", "hard_accuracy",
     *(f"commit_{m}{suffix}" for m in ("accuracy", "earliness", "hm")
       for suffix in ("", "_tau0.5", "_tau0.7", "_tau0.9", "_tau_area"))}
)
"""Metrics stored as fractions in [0, 1] and shown in percent."""

LAYOUT = schemas.layout()
NOISE_LEVELS: tuple[float, ...] = tuple(LAYOUT["noise_levels"])
REFERENCE_NOISE: float = float(LAYOUT["reference_noise"])
SPATIAL: tuple[int, ...] = tuple(LAYOUT["triggers"]["spatial"])
TEMPORAL: tuple[int, ...] = tuple(LAYOUT["triggers"]["temporal"])
PAPER_ORDER: tuple[str, ...] = ("geo", "trans", "lstm", "stgcnn", "simlpe", "fusion")
GPU_DEVICES: tuple[str, ...] = ("gpu", "cuda")


@dataclass(frozen=True)
class Estimate:
    """One number of the summary with its 95 % interval (``None`` where there is none) and count."""

    value: float
    ci_low: float | None = None
    ci_high: float | None = None
    n: int | None = None

    @property
    def has_interval(self) -> bool:
        """True when both interval ends are known."""
        return self.ci_low is not None and self.ci_high is not None

    def contains(self, x: float) -> bool:
        """True when ``x`` lies inside the closed interval (False when there is no interval)."""
        return self.has_interval and self.ci_low <= x <= self.ci_high  # type: ignore[operator]


def _num(x: object) -> float | None:
    try:
        f = float(x)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return None if math.isnan(f) else f


def normalise_device(device: object) -> str:
    """``"cpu"`` or ``"gpu"`` for the usual spellings (``cuda``, ``cuda:0``, ``GPU``); other names unchanged."""
    name = "" if device is None or (isinstance(device, float) and math.isnan(device)) else str(device).strip()
    low = name.lower()
    if low.startswith(GPU_DEVICES):
        return "gpu"
    return low


def _bad(path: Path, what: str, fix: str) -> ReportError:
    return ReportError(
        f"{path}: {what}. Expected the long-form summary CSV of docs/design.md section 7 with columns "
        f"{', '.join(SUMMARY_COLUMNS)} (as written by 'hint-eval score' or 'hint-eval run'). {fix}"
    )


def read_summary(path: str | Path) -> pd.DataFrame:
    """Read and check a summary CSV; return it with typed columns (trigger_value and numbers as float)."""
    path = Path(path)
    if not path.is_file():
        raise ReportError(
            f"summary CSV {path} does not exist. Expected a file written by 'hint-eval score SUBMISSION --out "
            f"{path}' or 'hint-eval run ... --out {path}'. Check the path or produce the file first."
        )
    try:
        df = pd.read_csv(path, dtype={"model": str, "trigger_type": str, "device": str, "metric": str},
                         keep_default_na=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise _bad(path, f"cannot be read as CSV ({exc})", "Regenerate it with 'hint-eval score'.") from None
    return check_summary(df, source=path)


def check_summary(df: pd.DataFrame, source: str | Path = "summary") -> pd.DataFrame:
    """Check a summary table (from a file or ``Results.summary``) and normalise its dtypes."""
    source = Path(str(source))
    missing = [c for c in SUMMARY_COLUMNS if c not in df.columns]
    if missing:
        raise _bad(source, f"column(s) {', '.join(missing)} are missing (found {', '.join(map(str, df.columns))})",
                   "Regenerate it with 'hint-eval score'; do not rename its columns.")
    if df.empty:
        raise _bad(source, "has no rows", "Score at least one submission first.")
    out = df.copy()
    out["model"] = out["model"].astype(str)
    out["trigger_type"] = out["trigger_type"].astype(str).str.strip()
    unknown = sorted(set(out["trigger_type"]) - set(TRIGGER_TYPES))
    if unknown:
        line = int(out.index[out["trigger_type"].isin(unknown)][0]) + 2
        raise _bad(source, f"line {line}: trigger_type {unknown[0]!r} is not one of {', '.join(TRIGGER_TYPES)}",
                   "Fix or drop that row.")
    for col in ("trigger_value", "noise", "value", "ci_low", "ci_high", "n"):
        numeric = pd.to_numeric(out[col], errors="coerce")
        bad = numeric.isna() & out[col].notna() & (out[col].astype(str).str.strip() != "")
        if bad.any():
            line = int(out.index[bad][0]) + 2
            raise _bad(source, f"line {line}: column {col} should be a number, found {out.loc[bad, col].iloc[0]!r}",
                       "Fix that cell or regenerate the file.")
        out[col] = numeric.astype(float)
    out["device"] = out["device"].map(normalise_device)
    out["metric"] = out["metric"].astype(str).str.strip()
    key = out[["model", "trigger_type", "trigger_value", "noise", "device", "metric"]].fillna(-1.0)
    # only rows with a value count: an empty "absent device" row beside a measured one is harmless
    valued = key.loc[out["value"].notna()]
    dup = valued.duplicated(keep=False).reindex(key.index, fill_value=False).to_numpy()
    if dup.any():
        lines = [int(i) + 2 for i in out.index[dup][:2]]
        row = out.loc[out.index[dup][0]]
        cell = " ".join(str(x) for x in (row["trigger_type"], _num(row["trigger_value"]), row["device"]) if x)
        raise _bad(source, f"lines {lines[0]} and {lines[1]} are the same cell (model {row['model']!r}, {cell}, "
                   f"noise {row['noise']}, metric {row['metric']!r}) twice", "Two runs of one model were probably "
                   "concatenated: give each its own model name ('hint-eval score --model NAME') or keep one.")
    return out




def notes_from_rows(rows: Iterable[Mapping[str, Any]], default_model: str = "",
                    ) -> tuple[dict[tuple, str], dict[tuple[str, str], str]]:
    """(cell key -> note, (model, device) -> "self-reported") from rows carrying ``note`` / ``source``.

    The rows are those of ``Results.details`` or of a summary's JSON twin.
    """
    notes: dict[tuple, str] = {}
    sources: dict[tuple[str, str], str] = {}
    for row in rows:
        model = str(row.get("model") or default_model)
        key = Summary._key(model, str(row.get("metric", "")), str(row.get("trigger_type", "")),
                           row.get("trigger_value"), row.get("noise"), row.get("device"))
        note = row.get("note")
        if isinstance(note, str) and note:
            notes[key] = note
        if row.get("trigger_type") == "all" and row.get("source") == "self-reported":
            sources[(model, normalise_device(row.get("device")))] = "self-reported"
    return notes, sources


def read_twin(csv_path: Path) -> tuple[dict[tuple, str], dict[tuple[str, str], str]]:
    """Notes and latency sources from the summary's JSON twin (same stem, ``.json``), when there is one.

    ``hint-eval score`` writes a ``note`` (why a value is missing) and a ``source``
    (computed | self-reported) on each row; ``hint-eval run`` writes ``absent_devices``
    (``"model/device": reason``). Returns (cell key -> note, (model, device) -> source). A
    missing or unreadable twin gives empty maps: the CSV alone is enough for a report.
    """
    notes: dict[tuple, str] = {}
    sources: dict[tuple[str, str], str] = {}
    try:
        doc = json.loads(csv_path.with_suffix(".json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return notes, sources
    if not isinstance(doc, dict):
        return notes, sources
    rows = [r for r in doc.get("results", []) or [] if isinstance(r, dict)]
    notes, sources = notes_from_rows(rows, default_model=str(doc.get("model", "")))
    for where, reason in (doc.get("absent_devices") or {}).items():
        model, _, device = str(where).rpartition("/")
        notes[("latency", model, normalise_device(device))] = f"{device} absent when measured: {reason}"
    return notes, sources


def read_twin_reliability(csv_path: Path) -> dict[str, dict[str, dict]]:
    """model -> noise (``f"{sigma:g}"``) -> reliability bins, from the JSON twin's ``reliability`` (``hint-eval
    score`` and ``hint-eval run`` write it); empty when the twin is missing, unreadable or has none."""
    try:
        doc = json.loads(csv_path.with_suffix(".json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    found = doc.get("reliability") if isinstance(doc, dict) else None
    if not isinstance(found, dict):
        return {}
    return {str(m): v for m, v in found.items() if isinstance(v, dict)}


SLICE_TABLE_COLUMNS: tuple[str, ...] = ("model", *SLICE_COLUMNS)


def read_slices(csv_path: Path) -> pd.DataFrame:
    """The slices written beside a summary (``<stem>.slices.csv``, by ``hint-eval score --by``); empty without."""
    path = slices_path(csv_path)
    if not path.is_file():
        return pd.DataFrame(columns=SLICE_TABLE_COLUMNS)
    try:
        df = pd.read_csv(path, dtype={"model": str, "by": str, "level": str, "range": str, "trigger_type": str,
                                      "metric": str})
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ReportError(f"{path}: cannot be read as CSV ({exc}). Expected the slices table 'hint-eval score "
                          "--by' writes beside its summary. Score the submission again with --by.") from None
    lacking = [c for c in SLICE_TABLE_COLUMNS if c not in df.columns]
    if lacking:
        found = ", ".join(map(str, df.columns))
        raise ReportError(f"{path}: column(s) {', '.join(lacking)} are missing (found {found}). "
                          f"Expected the slices table of 'hint-eval score --by' ({', '.join(SLICE_TABLE_COLUMNS)}). "
                          "Score the submission again with --by; do not rename its columns.")
    return df


class Summary:
    """Lookups into a checked summary table (and the notes of its JSON twin, when read from a file).

    ``reliability`` holds, per model and noise level, the reference condition's reliability
    bins (:func:`hint_eval.scoring.metrics.reliability`), when the twin or the scorer gave them.
    """

    def __init__(self, df: pd.DataFrame, notes: dict[tuple, str] | None = None,
                 latency_sources: dict[tuple[str, str], str] | None = None,
                 reliability: dict[str, dict[str, dict]] | None = None, slices: pd.DataFrame | None = None):
        self.df = df
        self.notes = dict(notes or {})
        self.latency_sources = dict(latency_sources or {})
        self.reliability = dict(reliability or {})
        self.slices = slices if slices is not None else pd.DataFrame(columns=SLICE_TABLE_COLUMNS)
        """Scenario slices (``hint-eval score --by``): model + hint_eval.scoring.slices.SLICE_COLUMNS."""
        self._index: dict[tuple, Estimate] = {}
        for row in df.itertuples(index=False):
            value = _num(row.value)
            if value is None:
                continue
            key = self._key(row.model, row.metric, row.trigger_type, row.trigger_value, row.noise, row.device)
            n = _num(row.n)
            self._index[key] = Estimate(value, _num(row.ci_low), _num(row.ci_high), None if n is None else int(n))

    @staticmethod
    def _key(model: str, metric: str, trigger_type: str, trigger_value: object, noise: object, device: object):
        tv = _num(trigger_value)
        nz = _num(noise)
        return (str(model), metric, trigger_type, None if tv is None else round(tv, 6),
                None if nz is None else round(nz, 6), normalise_device(device))

    @classmethod
    def from_csv(cls, path: str | Path) -> Summary:
        """Read, check and index a summary CSV (and its JSON twin's notes, if present)."""
        notes, sources = read_twin(Path(path))
        return cls(read_summary(path), notes, sources, read_twin_reliability(Path(path)), read_slices(Path(path)))

    def note(self, model: str, metric: str, trigger_type: str, trigger_value: float | None = None,
             noise: float | None = REFERENCE_NOISE, device: str = "") -> str | None:
        """Why a cell is missing, when the JSON twin says so."""
        if trigger_type == "all":
            found = self.notes.get(("latency", model, normalise_device(device)))
            if found:
                return found
            for key, text in self.notes.items():
                if key[0] == model and key[1] == metric and key[2] == "all" and key[5] == normalise_device(device):
                    return text
            return None
        return self.notes.get(self._key(model, metric, trigger_type, trigger_value, noise, device))

    def models(self) -> list[str]:
        """Model names, the paper's six first in its order, then the others in order of appearance."""
        seen = list(dict.fromkeys(self.df["model"]))
        return [m for m in PAPER_ORDER if m in seen] + [m for m in seen if m not in PAPER_ORDER]

    def get(self, model: str, metric: str, trigger_type: str, trigger_value: float | None = None,
            noise: float | None = REFERENCE_NOISE, device: str = "") -> Estimate | None:
        """The estimate for one cell, or ``None`` when the summary has no (finite) value for it."""
        return self._index.get(self._key(model, metric, trigger_type, trigger_value, noise, device))

    def reference(self, model: str, metric: str, noise: float = REFERENCE_NOISE) -> Estimate | None:
        """A reference-condition metric (spatial 3 m with temporal 5 s) at ``noise``."""
        return self.get(model, metric, "reference", None, noise)

    def latency(self, model: str, device: str, metric: str = "latency_ms_mean") -> Estimate | None:
        """A latency row (trigger_type ``all``); the noise column of latency rows is ignored."""
        dev = normalise_device(device)
        for key, est in self._index.items():
            if key[0] == model and key[1] == metric and key[2] == "all" and key[5] == dev:
                return est
        return None

    def devices(self) -> list[str]:
        """Devices that have latency rows."""
        return sorted({d for d in self.df.loc[self.df["trigger_type"] == "all", "device"] if d})

    def has_metric(self, metric: str, models: Iterable[str] | None = None) -> bool:
        """True when any (selected) model has a value for ``metric``."""
        wanted = set(models) if models is not None else None
        return any(k[1] == metric and (wanted is None or k[0] in wanted) for k in self._index)
