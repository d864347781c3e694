"""The result of scoring: the long-form summary of docs/design.md section 7, its JSON twin and a terminal table."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hint_eval.submission.testset import LABELS, REFERENCE_NOISE
from schemas.kit.atomic import write_files_atomically
from schemas.kit.version import package_version

SUMMARY_COLUMNS = ["model", "trigger_type", "trigger_value", "noise", "device", "metric", "value", "ci_low",
                   "ci_high", "n"]
"""The columns of the summary CSV, in order (docs/design.md section 7)."""
STAMP_COLUMNS = ["dataset_version", "manifest_sha256", "toolkit_version", "bootstrap", "seed"]
"""Provenance columns appended to every row of a written summary CSV (the same on every row of one scoring)."""
MEASURED_BY = "hint-eval run"
"""The ``measured_by`` of a meta.json latency entry that the toolkit's runner measured (written by
:mod:`hint_eval.models.latency`); the scorer marks such latency ``measured``, any other ``self-reported``."""


def toolkit_version() -> str:
    """The installed hint-bench version (package metadata)."""
    return package_version()


@dataclass
class Results:
    """Scores of one submission.

    ``details`` is the summary plus two columns: ``source`` (computed | self-reported) and
    ``note`` (why a value is missing, or where a self-reported figure came from). ``summary``
    has exactly the docs/design.md columns.
    """

    details: pd.DataFrame
    snapshot_predictions: pd.DataFrame
    meta: dict[str, Any]
    stamp: dict[str, Any]
    missing: list[dict[str, str]] = field(default_factory=list)
    model: str = "submission"
    slices: pd.DataFrame = field(default_factory=pd.DataFrame)
    """Scenario slices asked for with ``by`` (``model`` + ``hint_eval.scoring.slices.SLICE_COLUMNS``); empty
    without them."""

    @property
    def summary(self) -> pd.DataFrame:
        """Long-form results: model, trigger_type, trigger_value, noise, device, metric, value, ci_low, ci_high, n."""
        out = self.details[SUMMARY_COLUMNS].copy()
        out["trigger_value"] = out["trigger_value"].astype(np.float64)
        out["noise"] = out["noise"].astype(np.float64)
        out["n"] = out["n"].astype("Int64")
        return out.reset_index(drop=True)

    @property
    def notes(self) -> pd.DataFrame:
        """The rows that carry a note (missing values with their reason, self-reported latency)."""
        return self.details[self.details["note"] != ""].reset_index(drop=True)

    def value(self, metric: str, trigger_type: str, trigger_value: float | None = None,
              noise: float | None = 0.0) -> float:
        """One value of the summary (NaN if it is missing); trigger_value None for reference and latency rows."""
        d = self.details
        sel = (d["metric"] == metric) & (d["trigger_type"] == trigger_type)
        sel &= d["trigger_value"].isna() if trigger_value is None else d["trigger_value"] == trigger_value
        if noise is not None:
            sel &= np.isclose(d["noise"].astype(float), noise)
        hit = d.loc[sel, "value"]
        if hit.empty:
            raise KeyError(f"no {metric!r} row for {trigger_type} {trigger_value} at noise {noise}")
        return float(hit.iloc[0])

    def confusion(self, trigger_type: str, trigger_value: float | None = None, noise: float = 0.0) -> np.ndarray:
        """3x3 confusion matrix (rows true, columns predicted) of one cell; 'reference' pools the reference cells."""
        from hint_eval.scoring.metrics import confusion

        s = self.snapshot_predictions
        sel = self._cell(trigger_type, trigger_value, noise)
        return confusion(s.loc[sel, "label"].to_numpy(), s.loc[sel, "pred"].to_numpy(), len(LABELS))

    def to_json(self) -> dict[str, Any]:
        """Everything as one JSON-ready dict: stamp, model, meta, missing and the rows (with source and note)."""
        rows = []
        for rec in self.details.to_dict(orient="records"):
            rows.append({k: _plain(v) for k, v in rec.items()})
        slices = [{k: _plain(v) for k, v in rec.items()} for rec in self.slices.to_dict(orient="records")]
        return {"stamp": self.stamp, "model": self.model, "meta": self.meta, "missing": self.missing, "results": rows,
                "reliability": {self.model: self.reliability_by_noise()}, "slices": slices}

    def reliability_by_noise(self) -> dict[str, dict[str, list]]:
        """Reliability bins of the reference condition at each scored noise level (key: ``f"{noise:g}"``)."""
        if not len(self.snapshot_predictions):
            return {}
        return {f"{noise:g}": self.reliability("reference", None, noise)
                for noise in sorted(self.snapshot_predictions["noise"].unique())}

    def reliability(self, trigger_type: str = "reference", trigger_value: float | None = None,
                    noise: float = REFERENCE_NOISE) -> dict[str, list]:
        """Reliability-diagram bins of one cell's trigger-frame predictions (the bins of ``ece``)."""
        from hint_eval.scoring.metrics import reliability, top_probability

        s = self.snapshot_predictions.loc[self._cell(trigger_type, trigger_value, noise)]
        proba = s[["p_adversarial", "p_collaborative", "p_neutral"]].to_numpy(np.float64)
        return reliability(top_probability(proba), s["correct"].to_numpy())

    def _cell(self, trigger_type: str, trigger_value: float | None, noise: float) -> np.ndarray:
        """Rows of :attr:`snapshot_predictions` in one cell at ``noise``; 'reference' pools the reference cells."""
        from hint_eval.submission.testset import REFERENCE_CONDITION

        s = self.snapshot_predictions
        if trigger_type == "reference":
            sel = np.zeros(len(s), bool)
            for ttype, value in REFERENCE_CONDITION:
                sel |= ((s["trigger_type"] == ttype) & (s["trigger_value"] == value)).to_numpy()
        else:
            sel = ((s["trigger_type"] == trigger_type) & (s["trigger_value"] == trigger_value)).to_numpy()
        return sel & np.isclose(s["noise"].to_numpy(float), noise)

    def write(self, out_csv: str | Path) -> Path:
        """Write the summary CSV and its JSON twin (same stem, .json) as a set: both, or neither.

        With slices, ``<stem>.slices.csv`` joins the set; without them a slices file left there by an
        earlier scoring is removed, so the files beside each other always come from one scoring.
        """
        out_csv = Path(out_csv)
        csv = stamped(self.summary, self.stamp)
        csv["trigger_value"] = csv["trigger_value"].round().astype("Int64")
        text = json.dumps(self.to_json(), indent=2, allow_nan=False) + "\n"  # every payload before any write
        files = {out_csv: csv.to_csv(index=False, na_rep=""), out_csv.with_suffix(".json"): text}
        sliced = slices_path(out_csv)
        if len(self.slices):
            table = stamped(self.slices, self.stamp)
            table["trigger_value"] = table["trigger_value"].round().astype("Int64")
            files[sliced] = table.to_csv(index=False, na_rep="")
        write_files_atomically(files)
        if not len(self.slices):
            sliced.unlink(missing_ok=True)
        return out_csv

    def table(self) -> str:
        """A compact terminal table: accuracy, F1 and MTCP per cell and noise, then noise robustness."""
        d = self.details
        lines = [f"{self.model} on dataset {self.stamp.get('dataset_version')} "
                 f"(95% CI from {self.stamp.get('bootstrap')} bootstrap resamples over episodes)"]
        cells = d[d["trigger_type"].isin(["spatial", "temporal", "reference"]) & d["trigger_value"].notna()
                  | (d["trigger_type"] == "reference")]
        for noise in sorted(cells["noise"].dropna().unique()):
            lines.append(f"noise {noise:g}")
            lines.append(f"  {'cell':<14}{'n':>5}  {'accuracy':<22}{'f1':<22}{'mtcp (s)':<22}")
            at = cells[np.isclose(cells["noise"].astype(float), noise)]
            for (ttype, value), group in at.groupby(["trigger_type", "trigger_value"], sort=False, dropna=False):
                unit = {"spatial": " m", "temporal": " s"}.get(ttype, "")
                label = ttype if pd.isna(value) else f"{ttype} {int(value)}{unit}"
                get = group.set_index("metric")
                lines.append(f"  {label:<14}{_int(get.loc['accuracy', 'n']):>5}  "
                             + "".join(f"{_fmt(get, m):<22}" for m in ("accuracy", "f1", "mtcp")))
        lines += self._early_lines()
        drops = d[d["metric"] == "accuracy_drop"]
        if not drops.empty:
            parts = [f"{r.noise:g}: {r.value:+.3f}" if not math.isnan(r.value) else f"{r.noise:g}: missing"
                     for r in drops.itertuples()]
            lines.append(f"accuracy drop from noise {REFERENCE_NOISE:g} (reference condition): " + ", ".join(parts))
        latency = d[d["trigger_type"] == "all"]
        for r in latency.itertuples():
            lines.append(f"{r.metric} on {r.device}: {r.value:.3g} ms ({r.source})")
        for item in self.missing:
            lines.append(f"missing: {item['what']}: {item['reason']}")
        missing_time = d[(d["metric"] == "mtcp") & d["value"].isna()]
        if not missing_time.empty:
            lines.append(f"mtcp missing in {len(missing_time)} cell(s): {missing_time['note'].iloc[0]}")
        return "\n".join(lines)


    def _early_lines(self) -> list[str]:
        """Early recognition per noise level: both accuracy AUCs, the commitment metrics and the decision cost."""
        d = self.details
        early = d[(d["metric"] == "accuracy_auc") | (d["metric"].isin(EARLY_COMMIT) & (d["trigger_type"] == "episode"))]
        if early.empty:
            return []
        lines = ["early recognition"]
        for noise in sorted(early["noise"].dropna().unique()):
            at = early[np.isclose(early["noise"].astype(float), noise)]
            parts = []
            for r in at.itertuples():
                name = f"{r.trigger_type} auc" if r.metric == "accuracy_auc" else r.metric
                parts.append(f"{name} {_fmt(at.set_index(['metric', 'trigger_type']), (r.metric, r.trigger_type))}")
            lines.append(f"  noise {noise:g}: " + "; ".join(parts))
        return lines + self._slice_lines()

    def _slice_lines(self) -> list[str]:
        """Per slice level at the reference noise: reference accuracy and both accuracy AUCs."""
        s = self.slices
        if not len(s):
            return []
        s = s[np.isclose(s["noise"].astype(float), REFERENCE_NOISE)]
        lines = [f"slices (noise {REFERENCE_NOISE:g})"]
        for (by, level), group in s.groupby(["by", "level"], sort=False):
            get = group.assign(key=group["trigger_type"] + "/" + group["metric"]).set_index("key")
            parts = [f"{label} {_fmt(get, key) if key in get.index else 'missing'}"
                     for label, key in (("reference accuracy", "reference/accuracy"),
                                        ("spatial auc", "spatial/accuracy_auc"),
                                        ("temporal auc", "temporal/accuracy_auc"))]
            lines.append(f"  {by} {level} ({group['range'].iloc[0]}; {int(group['episodes'].iloc[0])} episodes): "
                         + "; ".join(parts))
        return lines


EARLY_COMMIT = ("commit_accuracy", "commit_earliness", "commit_hm", "commit_hm_tau_area", "avg_cost_area",
                "hard_accuracy")


def slices_path(out_csv: str | Path) -> Path:
    """Where the slices of the summary ``out_csv`` are written: ``<stem>.slices.csv`` beside it."""
    out_csv = Path(out_csv)
    return out_csv.with_name(f"{out_csv.stem}.slices.csv")


def stamped(summary: pd.DataFrame, stamp: dict[str, Any]) -> pd.DataFrame:
    """``summary`` with the :data:`STAMP_COLUMNS` appended, filled from ``stamp`` (empty where it has no value)."""
    out = summary.copy()
    for column in STAMP_COLUMNS:
        value = stamp.get(column)
        out[column] = "" if value is None else str(value)
    return out


def stamped_by_model(summary: pd.DataFrame, stamps: dict[str, dict[str, Any]]) -> pd.DataFrame:
    """A summary of several models with each model's :data:`STAMP_COLUMNS` from ``stamps[model]``."""
    out = summary.copy()
    for column in STAMP_COLUMNS:
        values = {m: "" if st.get(column) is None else str(st.get(column)) for m, st in stamps.items()}
        out[column] = out["model"].map(values).fillna("")
    return out


def _fmt(rows: pd.DataFrame, metric: Any) -> str:
    value, lo, hi = (float(rows.loc[metric, c]) for c in ("value", "ci_low", "ci_high"))
    if math.isnan(value):
        return "missing"
    if math.isnan(lo):
        return f"{value:.3f}"
    return f"{value:.3f} [{lo:.3f}, {hi:.3f}]"


def _int(value: Any) -> str:
    return "" if value is None or pd.isna(value) else str(int(value))


def _plain(value: Any) -> Any:
    """JSON-safe builtins: NaN and pandas NA become None."""
    if value is None or value is pd.NA:
        return None
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and math.isnan(value):
        return None
    return value

