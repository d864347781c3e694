"""``hint-eval run`` of the six baselines against a reference runner, in the same run, on the same data.

    python bench/bench_runner.py --data 1.0 [--ref 16d275e] [--noise 0.0 0.05 0.1] [--models ...]

The reference is the runner of git revision ``--ref`` (default: the state before issue 13),
exported with ``git archive`` and run from its own tree (its own code and shipped weights);
the candidate is this checkout. Both run as ``hint-eval run`` in a child process with the same
arguments, one after the other; the script prints the wall time of each, the per-model
prediction seconds each runner reports (with ``--threads`` > 1 the candidate predicts in worker
processes, so its per-model seconds overlap), each model's batch-1 CPU latency (mean ms) as
each runner measured it, the largest difference between the two runners' probabilities (the
predictions must stay the same) and the load average before and after. ``--quiet-latency`` also
runs this checkout with ``--threads 1`` (one model at a time, nothing beside it) and prints its
latencies as the reference the others are compared with.
"""

from __future__ import annotations

import argparse
import io
import os
import re
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
MODELS = ["geo", "trans", "lstm", "stgcnn", "simlpe", "fusion"]
PROBA = ["p_adversarial", "p_collaborative", "p_neutral"]


def export(ref: str, dest: Path) -> Path:
    """The tree of git revision ``ref`` under ``dest``."""
    data = subprocess.run(["git", "archive", ref], cwd=ROOT, check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        tar.extractall(dest, filter="data")
    return dest


def run_one(tree: Path, args: argparse.Namespace, work: Path, threads: int | None = None,
            ) -> tuple[float, dict[str, float], dict[str, float], Path]:
    """Wall seconds of ``hint-eval run`` from ``tree``, per-model prediction seconds and CPU latency (mean ms),
    and its submissions folder."""
    subs = work / "submissions"
    cmd = [sys.executable, "-c", "import sys; from hint_eval.cli import main; sys.argv[0] = 'hint-eval'; main()",
           "run", "--models", *args.models, "--noise", *map(str, args.noise), "--data", str(args.data),
           "--submissions", str(subs), "--out", str(work / "summary.csv"), "--latency-runs", str(args.latency_runs),
           "--bootstrap", str(args.bootstrap), "--threads", str(threads or args.threads)]
    env = {**os.environ, "PYTHONPATH": str(tree)}
    start = time.perf_counter()
    done = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{tree}: hint-eval run failed\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}")
    seconds = {m: float(s) for m, s in re.findall(r"^(\w+): \d+ predictions in ([\d.]+) s", done.stdout, re.M)}
    latency = {m: float(s) for m, s in re.findall(r"^(\w+): cpu latency mean ([\d.]+) ms", done.stdout, re.M)}
    return wall, seconds, latency, subs


def largest_difference(a: Path, b: Path, name: str) -> float:
    """Max |p_a - p_b| over the rows of two submissions of ``name``."""
    key = ["episode_id", "frame", "noise"]
    x = pd.read_parquet(a / name / "predictions.parquet").sort_values(key, ignore_index=True)
    y = pd.read_parquet(b / name / "predictions.parquet").sort_values(key, ignore_index=True)
    if len(x) != len(y) or not (x[key].to_numpy() == y[key].to_numpy()).all():
        return float("inf")
    return float(np.abs(x[PROBA].to_numpy(np.float64) - y[PROBA].to_numpy(np.float64)).max())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="1.0", help="dataset version or release folder")
    parser.add_argument("--ref", default="16d275e", help="git revision of the reference runner")
    parser.add_argument("--models", nargs="+", default=MODELS)
    parser.add_argument("--noise", nargs="+", type=float, default=[0.0, 0.05, 0.1])
    parser.add_argument("--latency-runs", type=int, default=10_000)
    parser.add_argument("--bootstrap", type=int, default=1000)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--quiet-latency", action="store_true",
                        help="also run this checkout with --threads 1, as the latency reference")
    args = parser.parse_args()
    if Path(args.data).is_dir():
        args.data = Path(args.data).resolve()
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        ref_tree = export(args.ref, tmp / "ref-tree")
        (tmp / "ref").mkdir()
        (tmp / "new").mkdir()
        ref_wall, ref_s, ref_ms, ref_subs = run_one(ref_tree, args, tmp / "ref")
        new_wall, new_s, new_ms, new_subs = run_one(ROOT, args, tmp / "new")
        quiet_ms: dict[str, float] = {}
        if args.quiet_latency:
            (tmp / "quiet").mkdir()
            quiet_wall, _, quiet_ms, _ = run_one(ROOT, args, tmp / "quiet", threads=1)
        print(f"hint-eval run --models {' '.join(args.models)} --noise {' '.join(map(str, args.noise))} "
              f"--data {args.data} (latency runs {args.latency_runs}, bootstrap {args.bootstrap}, "
              f"threads {args.threads})")
        nan = float("nan")
        print(f"{'model':<8} {'ref predict s':>14} {'new predict s':>14} {'max |dp|':>10} {'ref lat ms':>11} "
              f"{'new lat ms':>11} {'1-thread lat ms':>16}")
        for name in args.models:
            diff = largest_difference(ref_subs, new_subs, name)
            print(f"{name:<8} {ref_s.get(name, nan):>14.1f} {new_s.get(name, nan):>14.1f} {diff:>10.2g} "
                  f"{ref_ms.get(name, nan):>11.4f} {new_ms.get(name, nan):>11.4f} {quiet_ms.get(name, nan):>16.4f}")
        print(f"whole run: reference {ref_wall:.1f} s, this checkout {new_wall:.1f} s, "
              f"ratio new/ref {new_wall / ref_wall:.2f}")
        if args.quiet_latency:
            print(f"this checkout with --threads 1 (latency reference): {quiet_wall:.1f} s")
        print("load average (1, 5, 15 min) before: {:.2f} {:.2f} {:.2f}, after: {:.2f} {:.2f} {:.2f}".format(
            *load_before, *os.getloadavg()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
