"""Wall time of training all six baselines on a release (target: under 15 minutes on a 2-core machine).

Trains geo (threshold search), trans, lstm, stgcnn, simlpe and fusion (built from the lstm and
stgcnn of the same run) one after another with ``hint_eval.models.train.train_models``, seeded, with
``--threads`` torch threads, and prints each model's time, epochs, stopping reason and
validation accuracy. ``--out baselines/weights`` is how the shipped weights were made; the
default writes to a temporary folder and leaves the shipped weights alone.

    python bench/bench_training.py [--data 1.0] [--threads 2] [--out DIR] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 15 * 60
NAMES = ["geo", "trans", "lstm", "stgcnn", "simlpe", "fusion"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="1.0")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    from hint_eval.models.latency import hardware
    from hint_eval.models.train import train_models

    out = args.out or Path(tempfile.mkdtemp(prefix="hint-train-"))
    start = time.perf_counter()
    models = train_models(NAMES, data=args.data, seed=args.seed, out=out, threads=args.threads, progress=False)
    total = time.perf_counter() - start
    print(f"machine: {hardware()}; {args.threads} torch thread(s); data {args.data}; weights -> {out}")
    rows = []
    for name, model in models.items():
        info = model.training_info
        rows.append({"model": name, "seconds": info.get("wall_seconds"), "epochs": info.get("epochs_run"),
                     "stopped_by": info.get("stopped_by"), "val_accuracy": info.get("val_accuracy"),
                     "parameters": model.n_parameters()})
        print(f"  {name:<7} {info.get('wall_seconds'):>7} s  epochs {info.get('epochs_run')!s:>4}  "
              f"stopped by {info.get('stopped_by')!s:<15} val accuracy {info.get('val_accuracy')}")
    verdict = "ok" if total <= TARGET_S else "MISSES TARGET"
    print(f"total (data loading included) {total:.0f} s, target {TARGET_S} s: {verdict}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.json.with_suffix(".tmp")
        tmp.write_text(json.dumps({"hardware": hardware(), "threads": args.threads, "total_seconds": total,
                                   "rows": rows}, indent=2) + "\n")
        tmp.replace(args.json)
    return 0 if total <= TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
