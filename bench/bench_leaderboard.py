"""Leaderboard and report timings at paper scale (dataset 1.0: 300 test episodes, six entries).

Measures, in one run on this machine:
1. ranking six entries with the paired bootstrap (1000 resamples over episodes) as
   :func:`hint_eval.leaderboard.rank_entries` does it (one matrix product per entry),
   against a reference that resamples episodes in a Python loop with pandas (the obvious
   way), on the same data: the ratio is the speed-up. Both must give the same ranks.
2. rendering the report (three tables, four figures, side-by-side) and the static page.
Prints a Markdown block for docs/benchmarks.md.
"""

from __future__ import annotations

import platform
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hint_eval.leaderboard.output import write_leaderboard
from hint_eval.leaderboard.ranking import (
    Entry,
    Leaderboard,
    bootstrap_weights,
    rank_entries,
)
from hint_eval.report.synthetic import synthetic_rows

EPISODES = 300
RESAMPLES = 1000
MODELS = {"geo": 0.58, "trans": 0.823, "lstm": 0.745, "stgcnn": 0.837, "simlpe": 0.851, "fusion": 0.894}


@dataclass
class _Results:
    summary: pd.DataFrame
    snapshot_predictions: pd.DataFrame

    def confusion(self, trigger_type, trigger_value=None, noise=0.0):
        ref = self.snapshot_predictions
        m = np.zeros((3, 3), int)
        np.add.at(m, (ref["label"].to_numpy(), ref["pred"].to_numpy()), 1)
        return m


def _entries(root: Path) -> list[Entry]:
    rng = np.random.default_rng(0)
    labels = rng.integers(0, 3, EPISODES)
    base = pd.DataFrame(synthetic_rows())
    entries = []
    for name, acc in MODELS.items():
        snaps = []
        for ttype, tval in (("spatial", 3), ("temporal", 5)):
            ok = rng.random(EPISODES) < acc
            pred = np.where(ok, labels, (labels + 1) % 3)
            snaps.append(pd.DataFrame({"episode_id": [f"ep{e:04d}" for e in range(EPISODES)], "trigger_type": ttype,
                                       "trigger_value": tval, "noise": 0.0, "label": labels, "pred": pred,
                                       "correct": ok}))
        sp = pd.concat(snaps, ignore_index=True)
        summary = base[base["model"] == "geo"].copy()
        summary["model"] = name
        summary.loc[(summary["trigger_type"] == "reference") & (summary["metric"] == "accuracy")
                    & (summary["noise"] == 0.0), "value"] = sp["correct"].mean()
        folder = root / name
        folder.mkdir(parents=True, exist_ok=True)
        entries.append(Entry(folder, meta={"model": name, "modality": "lidar", "dataset_version": "1.0"},
                             results=_Results(summary, sp)))
    return entries


def _reference_ranking(entries: list[Entry], resamples: int, seed: int) -> list[tuple[str, int]]:
    """The loop version: resample episodes, recompute each entry's accuracy with pandas, compare neighbours."""
    accs = {e.name: e.results.snapshot_predictions["correct"].mean() for e in entries}
    order = sorted(entries, key=lambda e: -accs[e.name])
    episodes = sorted(order[0].results.snapshot_predictions["episode_id"].unique())
    weights = bootstrap_weights(len(episodes), resamples, seed)
    ranks = [(order[0].name, 1)]
    rank = 1
    for i in range(1, len(order)):
        diffs = []
        for b in range(resamples):
            drawn = pd.DataFrame({"episode_id": np.repeat(episodes, weights[b].astype(int))})
            a = drawn.merge(order[i - 1].results.snapshot_predictions, on="episode_id")["correct"].mean()
            c = drawn.merge(order[i].results.snapshot_predictions, on="episode_id")["correct"].mean()
            diffs.append(a - c)
        low = np.percentile(diffs, 2.5)
        if low > 0:
            rank = i + 1
        ranks.append((order[i].name, rank))
    return ranks


def main() -> None:
    import torch

    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        entries = _entries(Path(tmp))
        start = time.perf_counter()
        board: Leaderboard = rank_entries(entries, "1.0", bootstrap=RESAMPLES, seed=0)
        fast = time.perf_counter() - start
        start = time.perf_counter()
        reference = _reference_ranking(entries, RESAMPLES, 0)
        slow = time.perf_counter() - start
        ours = [(s.entry.name, s.rank) for s in board.standings]
        same = ours == reference
        start = time.perf_counter()
        out = write_leaderboard(board, Path(tmp) / "site")
        render = time.perf_counter() - start
        page_kb = (out.out_dir / "index.html").stat().st_size / 1024
    print("## Leaderboard and report (bench/bench_leaderboard.py)\n")
    print(f"Machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"1 torch thread; {len(MODELS)} entries, {EPISODES} episodes, {RESAMPLES} paired resamples.\n")
    print("| step | time | reference (same run) | ratio | target | met |")
    print("|---|---:|---:|---:|---|---|")
    print(f"| rank 6 entries, paired bootstrap | {fast * 1000:.0f} ms | {slow:.1f} s (pandas loop) | "
          f"{slow / fast:.0f}x faster | < 1 s | {'yes' if fast < 1 else 'no'} |")
    print(f"| write leaderboard.md/.csv, index.html, report (tables + 5 figures) | {render:.1f} s | – | – | < 15 s | "
          f"{'yes' if render < 15 else 'no'} |")
    print(f"| index.html size (figures inlined) | {page_kb:.0f} KiB | – | – | < 2048 KiB | "
          f"{'yes' if page_kb < 2048 else 'no'} |")
    print(f"\nSame ranks as the reference: {'yes' if same else 'NO'} ({ours}).")


if __name__ == "__main__":
    main()
