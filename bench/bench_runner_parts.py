"""Where a ``hint-eval run`` of the six baselines spends its CPU time, part by part, and the rate each model reaches.

    python bench/bench_runner_parts.py --data <2.0 release folder> [--episodes 60] [--json out.json]

On one thread in this process, for each model and its shipped weights:

- **predict**: the runner's own prediction path (:func:`hint_eval.run.runner.predict_episodes`, the
  whole-episode path where a model has one) on the first ``--episodes`` test episodes of each noise
  level, scaled to every present test frame of the three levels (540,000 on 2.0);
- **multiply-adds per frame** of that path, counted by ``torch.utils.flop_counter`` (for trans, on
  the decomposed layers, since the fused inference kernel is not counted; for lstm by formula, since
  the LSTM kernel is not counted), and the rate the prediction reaches (GMAC/s);
- **latency**: the runner's protocol, 10,500 batch-1 calls (500 warm-up + 10,000 timed), estimated
  from ``--latency-calls`` calls;
- **scoring**: ``hint_eval.score`` of the model's reference submission (1000 bootstrap resamples).

It also times a large single-thread SGEMM: the rate dense arithmetic reaches on this core. The sum
of the parts over the models, halved, is the least wall time two workers can take for them (the
run adds process start-up, input reading, ONNX export and writing on top).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from hint_data.release import NOISE_LEVELS, open_release
from hint_data.windows import Episodes, causal_windows, load_test_inputs
from hint_eval.api import batch_keys
from hint_eval.models import latency as lat
from hint_eval.models.registry import create
from hint_eval.run.runner import predict_episodes

ROOT = Path(__file__).resolve().parents[1]
MODELS = ["geo", "trans", "lstm", "stgcnn", "simlpe", "fusion"]
LATENCY_CALLS = 10_500  # the runner's 500 warm-up and 10,000 timed calls


def sample(episodes: Episodes, n: int) -> Episodes:
    """The first ``n`` episodes of ``episodes``."""
    arrays = {k: getattr(episodes, k)[:n] for k in ("episode_id", "present", "lidar", "skeleton", "track_valid")
              if getattr(episodes, k, None) is not None}
    return replace(episodes, **arrays)


def lstm_macs(model) -> float:
    """Multiply-adds per window of :class:`baselines.lstm.LSTMNet` (embedding, LSTM gates, heads)."""
    net = model.net
    embed = net.embed[0]
    per_step = embed.in_features * embed.out_features
    for layer in range(net.lstm.num_layers):
        inputs = net.lstm.input_size if layer == 0 else net.lstm.hidden_size
        per_step += 4 * net.lstm.hidden_size * (inputs + net.lstm.hidden_size)
    return model.window * per_step + net.lstm.hidden_size * 4


def macs_per_frame(model, episodes: Episodes) -> float:
    """Multiply-adds per predicted frame of the path the runner takes for ``model``."""
    if model.name == "lstm":
        return lstm_macs(model)
    net = model.net
    keys = tuple(model.input_keys)
    counter = FlopCounterMode(display=False)
    if hasattr(net, "episode_proba"):
        inputs = [torch.from_numpy(np.ascontiguousarray(getattr(episodes, k), dtype=np.float32)) for k in keys]
        valid = torch.from_numpy(episodes.present.astype(np.float32))
        with torch.inference_mode(), counter:
            net.episode_proba(*inputs, valid, model.window)
        return counter.get_total_flops() / 2 / int(episodes.present.sum())
    _, _, batch = next(causal_windows(episodes, model.window, keys, batch_size=512))
    inputs = [torch.from_numpy(a) for a in model.numpy_inputs(batch)]
    net.train()  # the decomposed layers, which the counter sees (no grad: dropout changes no count)
    try:
        with torch.no_grad(), counter:
            net(*inputs)
    finally:
        net.eval()
    return counter.get_total_flops() / 2 / inputs[0].shape[0]


def sgemm_rate(n: int = 1024, repeats: int = 20) -> float:
    """GMAC/s of an ``n`` x ``n`` x ``n`` single-precision matrix product on one thread."""
    a, b = torch.randn(n, n), torch.randn(n, n)
    torch.mm(a, b)
    start = time.perf_counter()
    for _ in range(repeats):
        torch.mm(a, b)
    return n**3 * repeats / (time.perf_counter() - start) / 1e9


def score_seconds(name: str, data: Path) -> float:
    """Seconds of ``hint_eval.score`` on the reference submission of ``name`` (1000 resamples)."""
    import hint_eval

    path = ROOT / "submissions" / "2.0" / name / "predictions.parquet"
    start = time.perf_counter()
    hint_eval.score(path, data=data, meta=path.parent / "meta.json", bootstrap=1000, seed=0, model=name)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="the 2.0 release folder")
    parser.add_argument("--episodes", type=int, default=60, help="test episodes per noise level that are predicted")
    parser.add_argument("--latency-calls", type=int, default=2000)
    parser.add_argument("--models", nargs="+", default=MODELS)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    torch.set_num_threads(1)
    release = open_release(args.data)
    load_before = os.getloadavg()
    gemm = sgemm_rate()
    score_seconds("geo", release.root)  # the scorer's imports, paid once by a run, not per model
    inputs: dict[float, Episodes] = {s: load_test_inputs(release, s, ("lidar", "skeleton")) for s in NOISE_LEVELS}
    total_frames = sum(int(e.present.sum()) for e in inputs.values())
    rows = []
    for name in args.models:
        model = create(name, data_version=release.version)
        keys = tuple(k for k in batch_keys(model.modality) if k != "valid")
        parts = [sample(inputs[s], args.episodes) for s in NOISE_LEVELS]
        frames = sum(int(p.present.sum()) for p in parts)
        reuses = bool(getattr(model, "components", ()))  # the runner reuses the components' predictions
        batch = getattr(model, "batch_windows", 2048)  # what the runner passes per call
        predict_episodes(model, parts[0], batch)  # warm-up: ONNX export, first-call allocations
        start = time.perf_counter()
        if not reuses:
            for part in parts:
                predict_episodes(model, part, batch)
        predict = (time.perf_counter() - start) * total_frames / frames
        macs = 0.0 if reuses or name == "geo" else macs_per_frame(model, parts[0])
        probe = next(causal_windows(parts[0], model.window, keys, batch_size=64))[2]
        probe = {k: v[-1:] for k, v in probe.items()}
        latency = lat.measure(model, probe, runs=args.latency_calls, warmup=100)
        rows.append({"model": name, "macs_per_frame": macs, "predict_s": predict,
                     "gmac_per_s": macs * total_frames / predict / 1e9 if macs and predict else 0.0,
                     "latency_ms": latency.mean_ms, "latency_s": latency.mean_ms * LATENCY_CALLS / 1e3,
                     "score_s": score_seconds(name, release.root), "reuses_components": reuses})
        print(f"{name}: done", file=sys.stderr, flush=True)
    print(f"data {release.root} ({total_frames} test frames over {len(NOISE_LEVELS)} noise levels; predictions "
          f"timed on the first {args.episodes} episodes of each level and scaled), one thread")
    print(f"single-thread SGEMM 1024^3: {gemm:.1f} GMAC/s")
    print(f"{'model':<8} {'kMAC/frame':>10} {'predict s':>10} {'GMAC/s':>7} {'lat ms':>7} {'latency s':>10} "
          f"{'score s':>8} {'sum s':>7}")
    for r in rows:
        r["sum_s"] = r["predict_s"] + r["latency_s"] + r["score_s"]
        print(f"{r['model']:<8} {r['macs_per_frame'] / 1e3:>10.0f} {r['predict_s']:>10.1f} {r['gmac_per_s']:>7.1f} "
              f"{r['latency_ms']:>7.3f} {r['latency_s']:>10.1f} {r['score_s']:>8.1f} {r['sum_s']:>7.1f}")
    total = sum(r["sum_s"] for r in rows)
    macs = sum(r["macs_per_frame"] for r in rows) * total_frames
    print(f"sum of the parts: {total:.1f} CPU s; two workers: at least {total / 2:.1f} s wall")
    print(f"all predictions at the SGEMM rate on two cores: {macs / (2 * gemm * 1e9):.1f} s "
          f"({macs / 1e9:.0f} GMAC)")
    print("load average (1, 5, 15 min) before: {:.2f} {:.2f} {:.2f}, after: {:.2f} {:.2f} {:.2f}".format(
        *load_before, *os.getloadavg()))
    if args.json:
        args.json.write_text(json.dumps({"sgemm_gmac_per_s": gemm, "frames": total_frames, "models": rows,
                                         "sum_s": total}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
