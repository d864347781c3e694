"""Per-frame latency of the six baselines at batch size 1: the toolkit's path against plain eager PyTorch.

For each baseline, in one run on this machine, with one intra-op thread: ``predict_proba`` as
the runner times it (ONNX Runtime for the networks, pure Python for ``geo``), the same weights
in plain eager PyTorch (autograd on, the reference of the ratio) and in eager
``torch.inference_mode``. Each figure: ``--runs`` calls (default 10,000) after ``--warmup``
calls, mean / p50 / p95 in ms. Targets: the paper's Table 1 CPU column, and >= 2x faster than
eager. Shipped weights are used when present (latency does not depend on the values).

    python bench/bench_latency.py [--runs 10000] [--json results/bench_latency.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

from hint_eval.models.checks import synthetic_episodes
from hint_eval.models.latency import hardware, measure
from hint_eval.models.registry import create, model_class

PAPER_CPU_MS = {"geo": 0.01, "trans": 0.45, "lstm": 0.68, "stgcnn": 0.82, "simlpe": 1.20, "fusion": 1.95}


def _batch() -> dict[str, np.ndarray]:
    from hint_data.windows import causal_windows

    eps = synthetic_episodes(1, 40, seed=0)
    _, _, batch = next(causal_windows(eps, 30, ("lidar", "skeleton"), batch_size=10**6))
    return {k: v[-1:] for k, v in batch.items()}  # one full 30-frame window


def _model(name: str):
    try:
        return create(name), "shipped weights"
    except Exception:  # not trained yet: same architecture, initial weights
        return model_class(name)(), "initial weights (none shipped)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10_000)
    parser.add_argument("--warmup", type=int, default=500)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    batch = _batch()
    print(f"machine: {hardware()}; torch {torch.__version__}; 1 thread; batch 1; {args.runs} calls after "
          f"{args.warmup} warm-up calls")
    print(f"{'model':<8} {'toolkit mean/p50/p95 ms':<26} {'eager mean ms':>13} {'inference_mode':>15} "
          f"{'speed-up':>9} {'paper':>6}  verdict")
    rows, failures = [], 0
    for name, target in PAPER_CPU_MS.items():
        model, weights = _model(name)
        fast = measure(model, batch, "cpu", args.runs, args.warmup)
        row = {"model": name, "weights": weights, "toolkit": fast.meta_entry(), "paper_cpu_ms": target}
        eager_ref = model.eager_reference()
        speedup = None
        eager_text = inf_text = "-"
        if eager_ref is not None:
            eager = measure(model, batch, "cpu", args.runs, args.warmup, fn=eager_ref)

            def inference(b, _ref=eager_ref):
                with torch.inference_mode():
                    return _ref(b)

            infm = measure(model, batch, "cpu", args.runs, args.warmup, fn=inference)
            speedup = eager.mean_ms / fast.mean_ms
            row.update(eager=eager.meta_entry(), inference_mode=infm.meta_entry(), speedup=speedup)
            eager_text, inf_text = f"{eager.mean_ms:.4f}", f"{infm.mean_ms:.4f}"
        ok = fast.mean_ms <= target and (speedup is None or speedup >= 2.0)
        failures += not ok
        row["meets_targets"] = ok
        rows.append(row)
        print(f"{name:<8} {fast.mean_ms:.4f}/{fast.p50_ms:.4f}/{fast.p95_ms:.4f}{'':<5} {eager_text:>13} "
              f"{inf_text:>15} {f'{speedup:.1f}x' if speedup else '-':>9} {target:>6}  "
              f"{'ok' if ok else 'MISSES TARGET'}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        tmp = args.json.with_suffix(".tmp")
        tmp.write_text(json.dumps({"hardware": hardware(), "runs": args.runs, "rows": rows}, indent=2) + "\n")
        tmp.replace(args.json)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
