"""How fast ``hgb`` predicts every test frame, part by part, against the window path and lstm in the same run.

    python bench/bench_hgb.py --data <2.0 release folder> [--episodes 60] [--json out.json]

On one thread, with the shipped 2.0 trees, on the first ``--episodes`` test episodes of each noise
level (scaled to every present test frame of the three levels, 540,000 on 2.0):

- **frames path**: :meth:`baselines.hgb.HGBModel.predict_frames` (what ``hint-eval run`` calls), split
  into the per-frame series, the window summaries and the forest;
- **window path**: :meth:`~baselines.hgb.HGBModel.predict_proba` on the runner's causal windows (every
  frame's series recomputed in each of its 30 windows): the reference the frames path is measured against;
- **lstm**: the runner's path of the shipped lstm on the same episodes, a learned baseline for scale.

Both hgb paths must give the same probabilities (checked, 1e-5). Each figure is given as wall and as
process CPU seconds: on a shared machine the wall time mostly measures the other jobs.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from hint_data.release import NOISE_LEVELS, open_release
from hint_data.windows import causal_windows, load_test_inputs, window_view
from hint_eval.models.registry import create
from hint_eval.run.runner import predict_episodes


class Clock:
    """Wall and process CPU seconds since the last call."""

    def __init__(self) -> None:
        self.wall, self.cpu = time.perf_counter(), time.process_time()

    def lap(self) -> tuple[float, float]:
        wall, cpu = time.perf_counter(), time.process_time()
        out = (wall - self.wall, cpu - self.cpu)
        self.wall, self.cpu = wall, cpu
        return out


def frames_parts(model, episodes) -> dict[str, tuple[float, float]]:
    """(wall, CPU) seconds of each part of the frames path (the same steps as ``predict_frames``)."""
    from baselines.window_summaries import features_from_series, lidar_series, skeleton_series, track_mask

    clock = Clock()
    series = (lidar_series(episodes.lidar), track_mask(episodes.lidar, episodes.present),
              *skeleton_series(episodes.skeleton))
    parts = {"series": clock.lap()}
    lidar_s, track, skeleton_s, person = series
    views = [window_view(a, model.window) for a in (lidar_s, track, skeleton_s, person & episodes.present,
                                                    episodes.present)]
    e, f = np.nonzero(episodes.present)
    x = features_from_series(*[np.ascontiguousarray(v[e, f]) for v in views])
    parts["summaries"] = clock.lap()
    model.forest.predict_proba(x)
    parts["forest"] = clock.lap()
    return parts


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="2.0")
    parser.add_argument("--episodes", type=int, default=60)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    release = open_release(args.data)
    hgb, lstm = create("hgb", data_version=release.version), create("lstm", data_version=release.version)
    totals = {k: np.zeros(2) for k in ("frames_path", "window_path", "lstm", "series", "summaries", "forest")}
    sampled = present = 0
    worst = 0.0
    with threadpool_limits(limits=1):
        for level in NOISE_LEVELS:
            everything = load_test_inputs(release, level)
            present += int(everything.present.sum())
            episodes = everything.select(slice(0, args.episodes))
            sampled += int(episodes.present.sum())
            clock = Clock()
            fast = hgb.predict_frames(episodes)
            totals["frames_path"] += clock.lap()
            for part, seconds in frames_parts(hgb, episodes).items():
                totals[part] += seconds
            clock = Clock()
            slow = np.concatenate([hgb.predict_proba(batch) for _, _, batch in
                                   causal_windows(episodes, hgb.window, ("lidar", "skeleton"), hgb.batch_windows)])
            totals["window_path"] += clock.lap()
            worst = max(worst, float(np.abs(fast - slow).max()))
            clock = Clock()
            predict_episodes(lstm, episodes, batch_size=lstm.batch_windows)
            totals["lstm"] += clock.lap()
    scale = present / sampled
    result = {
        "machine": _machine(), "sampled_frames": sampled, "test_frames": present, "iterations": hgb.forest.n_iterations,
        "nodes": hgb.forest.n_nodes, "max_abs_difference": worst,
        "wall_seconds_for_all_test_frames": {k: round(float(v[0]) * scale, 1) for k, v in totals.items()},
        "cpu_seconds_for_all_test_frames": {k: round(float(v[1]) * scale, 1) for k, v in totals.items()},
        "window_path_over_frames_path_cpu": round(float(totals["window_path"][1] / totals["frames_path"][1]), 2),
        "frames_path_over_lstm_cpu": round(float(totals["frames_path"][1] / totals["lstm"][1]), 2),
    }
    print(json.dumps(result, indent=2))
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0 if worst <= 1e-5 else 1


def _machine() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


if __name__ == "__main__":
    sys.exit(main())
