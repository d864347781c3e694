"""A synthetic long-form summary (docs/design.md section 7) to try ``hint-eval report`` on, with nothing run.

The rows are in the exact format of ``hint-eval score``: reference rows with an empty trigger_value,
latency rows with trigger_type ``all`` and a device. Three made-up models (geo, lstm, fusion, at
about their paper accuracies) and a few cells left out on purpose, to show how the report marks a
missing number (``n/a`` with a footnote): fusion has no MTCP at 1 m, lstm no GPU latency and no
sigma 0.1::

    python -c "from hint_eval.report.synthetic import synthetic_summary; synthetic_summary('s.csv')"
    hint-eval report s.csv --out report/

The toolkit's report tests and bench/bench_leaderboard.py use the same rows.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hint_eval.report.data import NOISE_LEVELS, SPATIAL, SUMMARY_COLUMNS, TEMPORAL

MODELS: dict[str, float] = {"geo": 0.58, "lstm": 0.745, "fusion": 0.894}
"""The made-up models and their reference accuracy at sigma 0."""


def _row(model: str, ttype: str, tval: float, noise: float, metric: str, value: float, half: float | None = None,
         n: int = 300, device: str = "") -> dict[str, Any]:
    low, high = (value - half, value + half) if half is not None else (np.nan, np.nan)
    return {"model": model, "trigger_type": ttype, "trigger_value": tval, "noise": noise, "device": device,
            "metric": metric, "value": value, "ci_low": low, "ci_high": high, "n": n}


def synthetic_rows() -> list[dict[str, Any]]:
    """The summary's rows (dicts with the :data:`SUMMARY_COLUMNS` keys) for the three :data:`MODELS`."""
    rows = []
    for k, (model, acc) in enumerate(MODELS.items()):
        noises = NOISE_LEVELS if model != "lstm" else NOISE_LEVELS[:2]
        for noise in noises:
            a = acc - 0.4 * noise * (3 - k)
            for metric, offset in (("accuracy", 0.0), ("precision", 0.01), ("recall", -0.01), ("f1", 0.0)):
                rows.append(_row(model, "reference", np.nan, noise, metric, a + offset, 0.03, 600))
            rows.append(_row(model, "reference", np.nan, noise, "accuracy_drop", acc - a, 0.02, 600))
            for r in SPATIAL:
                rows.append(_row(model, "spatial", r, noise, "accuracy", a - 0.02 * r, 0.05))
                if not (model == "fusion" and r == 1):
                    rows.append(_row(model, "spatial", r, noise, "mtcp", 6 - 4 * acc + 0.3 * r, 0.2))
            for tau in TEMPORAL:
                rows.append(_row(model, "temporal", tau, noise, "accuracy", a - 0.1 + 0.02 * tau, 0.05))
                rows.append(_row(model, "temporal", tau, noise, "mtcp", 7 - 4 * acc - 0.2 * tau, 0.2))
        for stat, f in (("latency_ms_mean", 1.0), ("latency_ms_p50", 0.9), ("latency_ms_p95", 1.5)):
            rows.append(_row(model, "all", np.nan, np.nan, stat, f * (0.01 + k * 0.9), None, 2000, "cpu"))
            if model != "lstm":
                rows.append(_row(model, "all", np.nan, np.nan, stat, f * (0.005 + k * 0.1), None, 2000, "gpu"))
    return rows


def synthetic_summary(path: str | Path) -> Path:
    """Write the synthetic summary CSV to ``path`` and return it (as a :class:`~pathlib.Path`)."""
    path = Path(path)
    pd.DataFrame(synthetic_rows(), columns=list(SUMMARY_COLUMNS)).to_csv(path, index=False)
    return path
