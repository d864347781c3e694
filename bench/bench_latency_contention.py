"""How much a model's batch-1 latency grows when another model predicts on the other core.

    python bench/bench_latency_contention.py --data <2.0 release folder> [--rounds 5] [--calls 2000]

``hint-eval run --threads 2`` runs two single-threaded workers. This measures, for each model, the
runner's latency protocol (:func:`hint_eval.models.latency.measure`, one thread, batch 1) alone and
while a second process runs a batched prediction in a loop (``--load-model``, default stgcnn, the
longest prediction of a run), the two alternating in ``--rounds`` rounds so that the machine's drift
falls on both alike. It prints each model's mean of the alone and the loaded latencies and their
ratio: the error a latency timed beside a prediction would carry.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import time
from pathlib import Path

import numpy as np
from bench_runner_parts import sample  # this folder's, on the path when run as a script

from hint_data.release import open_release
from hint_data.windows import causal_windows, load_test_inputs
from hint_eval.api import batch_keys
from hint_eval.models import latency as lat
from hint_eval.models.registry import create
from hint_eval.run.runner import predict_episodes

MODELS = ["geo", "trans", "lstm", "stgcnn", "simlpe", "fusion"]


def _predict_when_asked(root: str, name: str, ready, go, stop) -> None:
    """The other core's work: ``name`` predicting the first 20 test episodes on one thread while ``go`` is set."""
    import torch

    torch.set_num_threads(1)
    release = open_release(root)
    model = create(name, data_version=release.version)
    episodes = sample(load_test_inputs(release, 0.0, ("lidar", "skeleton")), 20)
    batch = getattr(model, "batch_windows", 2048)
    predict_episodes(model, episodes, batch)  # compiled before any timing
    ready.set()
    while not stop.is_set():
        if go.wait(timeout=0.1):
            predict_episodes(model, episodes, batch)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="the 2.0 release folder")
    parser.add_argument("--models", nargs="+", default=MODELS)
    parser.add_argument("--load-model", default="stgcnn", help="the model predicting on the other core")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--calls", type=int, default=2000, help="timed calls per measurement (after 200 warm-up)")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    root = str(Path(args.data).resolve())
    release = open_release(root)
    episodes = load_test_inputs(release, 0.0, ("lidar", "skeleton"))
    load_before = os.getloadavg()
    context = multiprocessing.get_context("spawn")
    ready, go, stop = context.Event(), context.Event(), context.Event()
    other = context.Process(target=_predict_when_asked, args=(root, args.load_model, ready, go, stop), daemon=True)
    other.start()
    ready.wait()
    rows = []
    for name in args.models:
        model = create(name, data_version=release.version)
        keys = tuple(k for k in batch_keys(model.modality) if k != "valid")
        probe = next(causal_windows(episodes, model.window, keys, batch_size=64))[2]
        probe = {k: v[-1:] for k, v in probe.items()}
        lat.measure(model, probe, runs=200, warmup=50)  # compile (ONNX export) outside the timing
        alone, loaded = [], []
        for _ in range(args.rounds):
            alone.append(lat.measure(model, probe, runs=args.calls, warmup=200).mean_ms)
            go.set()
            time.sleep(0.5)  # the other process is in its prediction loop
            loaded.append(lat.measure(model, probe, runs=args.calls, warmup=200).mean_ms)
            go.clear()
            time.sleep(0.5)  # and out of it (its current call ends)
        rows.append((name, float(np.mean(alone)), float(np.mean(loaded))))
        print(f"{name}: done", file=sys.stderr, flush=True)
    stop.set()
    other.join()
    print(f"data {root}; batch-1 latency on one thread, {args.calls} calls x {args.rounds} rounds, alone and while "
          f"{args.load_model} predicts in another process")
    print(f"{'model':<8} {'alone ms':>9} {'beside ms':>10} {'ratio':>6}")
    for name, a, b in rows:
        print(f"{name:<8} {a:>9.4f} {b:>10.4f} {b / a:>6.2f}")
    print("load average (1, 5, 15 min) before: {:.2f} {:.2f} {:.2f}, after: {:.2f} {:.2f} {:.2f}".format(
        *load_before, *os.getloadavg()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
