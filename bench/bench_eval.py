"""Benchmark submission validation and scoring at the 1.0 test-set size.

Builds (once, cached under ``--cache``) a synthetic release in the exact layout with 100 test
episodes per class x 600 frames (tests/fakes.py), writes a complete random submission CSV
(300 episodes x 600 frames x 3 noise levels = 540,000 rows), and measures in child processes
(so peak memory is that of the job alone):

- ``validate``: hint_eval.validate on the CSV (reading included);
- ``score``: hint_eval.score on the CSV, which validates first, with ``--bootstrap`` resamples;
- the reference: jsonschema ``Draft202012Validator.validate`` row by row on a sample of the
  same rows (already converted to dicts, so reading is not counted against it), extrapolated
  to all rows.

Prints the figures and a Markdown block for docs/benchmarks.md. Targets (issue 5): score < 5 s,
peak memory < 1 GB, validation >= 20x faster than the row-by-row reference.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import hint_eval
job, path, data, bootstrap = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
t1 = time.perf_counter()
if job == "validate":
    report = hint_eval.validate(path, data=data)
    rows = report.rows
else:
    results = hint_eval.score(path, data=data, bootstrap=bootstrap)
    rows = int(len(results.summary))
t2 = time.perf_counter()
# VmHWM (peak RSS of this process image), not ru_maxrss, which keeps the forking parent's peak
hwm = next(line for line in open("/proc/self/status") if line.startswith("VmHWM"))
print(json.dumps({"import_s": t1 - t0, "job_s": t2 - t1, "rows": rows, "peak_mb": int(hwm.split()[1]) / 1024}))
"""


def build(cache: Path, per_class: int, frames: int) -> Path:
    """The cached synthetic release and the complete submission CSV beside it."""
    import numpy as np
    import pandas as pd

    from tests.fakes import build_fake_release

    release = cache / "hint-bench-eval"
    if not (release / "manifest.json").is_file():
        print(f"building a release with {per_class} test episodes per class x {frames} frames ...", flush=True)
        build_fake_release(cache, version="bench-eval", train_per_class=1, test_per_class=per_class, frames=frames)
    submission = cache / "complete.csv"
    if not submission.is_file():
        from hint_eval.submission.testset import load_testset

        testset = load_testset(release)
        rng = np.random.default_rng(0)
        n = testset.complete_rows
        codes = np.repeat(np.arange(testset.n_episodes), testset.frames)
        frame = np.concatenate([np.arange(f) for f in testset.frames])
        parts = []
        for level in testset.noise_levels:
            proba = rng.dirichlet([1.0, 1.0, 1.0], size=n)
            parts.append(pd.DataFrame({"episode_id": testset.episodes[codes], "frame": frame, "noise": level,
                                       "p_adversarial": proba[:, 0], "p_collaborative": proba[:, 1],
                                       "p_neutral": proba[:, 2]}))
        import hint_eval

        hint_eval.write_submission(pd.concat(parts, ignore_index=True), submission)
    return submission


def child(job: str, submission: Path, release: Path, bootstrap: int) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, job, str(submission), str(release), str(bootstrap)],
                         check=True, capture_output=True, text=True, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


def jsonschema_rate(submission: Path, sample: int) -> tuple[float, int]:
    """Seconds per row of jsonschema row-by-row validation, over ``sample`` rows of the submission."""
    import pyarrow.csv as pacsv
    from jsonschema import Draft202012Validator

    from hint_eval.submission.reading import row_schema

    table = pacsv.read_csv(submission)
    rows = table.slice(0, sample).to_pylist()
    validator = Draft202012Validator(row_schema())
    t = time.perf_counter()
    for row in rows:
        validator.validate(row)
    return (time.perf_counter() - t) / len(rows), table.num_rows


def _met(ok: bool) -> str:
    return "(met)" if ok else "(MISSED)"


def main() -> int:
    import numpy as np

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "hint-bench-eval-cache")
    parser.add_argument("--per-class", type=int, default=100)
    parser.add_argument("--frames", type=int, default=600)
    parser.add_argument("--bootstrap", type=int, default=1000)
    parser.add_argument("--sample", type=int, default=10000, help="rows timed with jsonschema (then extrapolated)")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    submission = build(args.cache, args.per_class, args.frames)
    release = args.cache / "hint-bench-eval"

    # Interleaved: each repeat runs the three jobs back to back, so a ratio compares like with like on a
    # shared machine; the medians are reported.
    runs = []
    for _ in range(args.repeats):
        v_run = child("validate", submission, release, 0)
        s_run = child("score", submission, release, args.bootstrap)
        per_row, n_rows = jsonschema_rate(submission, args.sample)
        runs.append({"validate": v_run, "score": s_run, "per_row": per_row,
                     "speedup": per_row * n_rows / v_run["job_s"]})
    v = float(np.median([r["validate"]["job_s"] for r in runs]))
    s = float(np.median([r["score"]["job_s"] for r in runs]))
    per_row = float(np.median([r["per_row"] for r in runs]))
    speedup = float(np.median([r["speedup"] for r in runs]))
    peak = max(max(r["validate"]["peak_mb"], r["score"]["peak_mb"]) for r in runs)
    reference = per_row * n_rows
    load = os.getloadavg()[0]
    print(json.dumps({"rows": n_rows, "load_1min": load, "validate_s": v, "score_s": s, "peak_mb": peak,
                      "jsonschema_us_per_row": per_row * 1e6, "jsonschema_extrapolated_s": reference,
                      "speedup": speedup, "runs": runs}, indent=2))
    cpu = os.cpu_count()
    print(f"""
| measurement ({n_rows:,} rows, {cpu} CPUs, load {load:.1f}, median of {args.repeats}) | value | target |
|---|---|---|
| `hint_eval.validate` (CSV read + every check) | {v:.2f} s | |
| `hint_eval.score`, validation included, B = {args.bootstrap} | {s:.2f} s | < 5 s {_met(s < 5)} |
| peak memory (VmHWM of the job's process) | {peak:.0f} MB | < 1024 MB {_met(peak < 1024)} |
| jsonschema row by row ({args.sample:,}-row sample, extrapolated) | {reference:.1f} s ({per_row * 1e6:.1f} us/row) | |
| validation speed-up over row-by-row jsonschema (median ratio) | {speedup:.0f}x | >= 20x {_met(speedup >= 20)} |
""")
    return 0 if s < 5 and peak < 1024 and speedup >= 20 else 1


if __name__ == "__main__":
    sys.exit(main())
