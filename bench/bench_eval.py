"""Benchmark submission validation and scoring at the 1.0 test-set size.

Builds (once, cached under ``--cache``) a synthetic release in the exact layout with 100 test
episodes per class x 600 frames (hint_data.synthetic.make_release), writes a complete random submission CSV
(300 episodes x 600 frames x 3 noise levels = 540,000 rows), and measures in child processes
(so peak memory is that of the job alone):

- ``validate``: hint_eval.validate on the CSV (reading included);
- ``score``: hint_eval.score on the CSV, which validates first, with ``--bootstrap`` resamples
  and every metric (the early-recognition ones of issue 11 and the decision ones of issue 22
  included);
- ``score --by``: the same with the scenario slices the fake release's truth allows (pause and
  speed, issue 22);
- ``score (baseline)``: the same call as ``score`` on the scoring code of ``--baseline-ref``
  (default: main just before issue 22's decision metrics landed), extracted with ``git archive``
  into a temporary folder and imported from there, so the baseline is the real earlier code, not
  the new code with parts switched off;
- the reference: jsonschema ``Draft202012Validator.validate`` row by row on a sample of the
  same rows (already converted to dicts, so reading is not counted against it), extrapolated
  to all rows.

Prints the figures and a Markdown block for docs/benchmarks.md. Targets (issues 5, 11 and 22): score
< 5 s with every metric, peak memory < 1 GB, validation >= 20x faster than the row-by-row
reference.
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

BASELINE_REF = "c3fea917e2f4394d6ba7efbd10c8e211f2c99539"
"""main just before the decision metrics and slices (issue 22): the scoring they are compared against (issue 11's
run used c3271dd, just before the early-recognition metrics)."""
BASELINE_PATHS = ("hint_eval", "hint_data", "schemas", "generator")

CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import hint_eval
assert hint_eval.__file__.startswith(sys.argv[5]), (hint_eval.__file__, sys.argv[5])  # the code meant to be timed
job, path, data, bootstrap = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
t1, c1 = time.perf_counter(), time.process_time()
if job == "validate":
    report = hint_eval.validate(path, data=data)
    rows = report.rows
elif job == "score-by":
    results = hint_eval.score(path, data=data, bootstrap=bootstrap, by=["pause", "speed"])
    rows = int(len(results.summary) + len(results.slices))
else:
    results = hint_eval.score(path, data=data, bootstrap=bootstrap)
    rows = int(len(results.summary))
t2, c2 = time.perf_counter(), time.process_time()
# VmHWM (peak RSS of this process image), not ru_maxrss, which keeps the forking parent's peak
hwm = next(line for line in open("/proc/self/status") if line.startswith("VmHWM"))
print(json.dumps({"import_s": t1 - t0, "job_s": t2 - t1, "cpu_s": c2 - c1, "rows": rows,
                  "peak_mb": int(hwm.split()[1]) / 1024}))
"""


def build(cache: Path, per_class: int, frames: int) -> Path:
    """The cached synthetic release and the complete submission CSV beside it."""
    import numpy as np
    import pandas as pd

    from hint_data.synthetic import make_release

    release = cache / "hint-bench-eval"
    if not (release / "manifest.json").is_file():
        print(f"building a release with {per_class} test episodes per class x {frames} frames ...", flush=True)
        make_release(cache, version="bench-eval", train_per_class=1, test_per_class=per_class, frames=frames)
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


def child(job: str, submission: Path, release: Path, bootstrap: int, code: Path = ROOT) -> dict:
    """Run one job in a fresh interpreter whose ``hint_eval`` is imported from ``code`` (its working folder)."""
    out = subprocess.run([sys.executable, "-c", CHILD, job, str(submission), str(release), str(bootstrap),
                          str(code)], check=True, capture_output=True, text=True, cwd=code)
    return json.loads(out.stdout.strip().splitlines()[-1])


def extract_baseline(ref: str, dest: Path) -> Path:
    """The toolkit's packages as of git ``ref``, unpacked under ``dest`` (``git archive``, nothing installed)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", ref, *BASELINE_PATHS],
                             check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    return dest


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
    parser.add_argument("--baseline-ref", default=BASELINE_REF, help="git revision whose scoring is the reference")
    args = parser.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    submission = build(args.cache, args.per_class, args.frames)
    release = args.cache / "hint-bench-eval"
    baseline = extract_baseline(args.baseline_ref, Path(tempfile.mkdtemp(prefix="hint-bench-baseline-")))

    # Interleaved: each repeat runs the three jobs back to back, so a ratio compares like with like on a
    # shared machine; the medians are reported.
    runs = []
    for _ in range(args.repeats):
        v_run = child("validate", submission, release, 0)
        s_run = child("score", submission, release, args.bootstrap)
        by_run = child("score-by", submission, release, args.bootstrap)
        b_run = child("score", submission, release, args.bootstrap, code=baseline)
        per_row, n_rows = jsonschema_rate(submission, args.sample)
        runs.append({"validate": v_run, "score": s_run, "score_by": by_run, "score_baseline": b_run,
                     "per_row": per_row, "speedup": per_row * n_rows / v_run["job_s"],
                     "vs_baseline": s_run["job_s"] / b_run["job_s"]})
    v = float(np.median([r["validate"]["job_s"] for r in runs]))
    s = float(np.median([r["score"]["job_s"] for r in runs]))
    s_by = float(np.median([r["score_by"]["job_s"] for r in runs]))
    rows_by = runs[-1]["score_by"]["rows"]
    b = float(np.median([r["score_baseline"]["job_s"] for r in runs]))
    s_cpu = float(np.median([r["score"]["cpu_s"] for r in runs]))
    b_cpu = float(np.median([r["score_baseline"]["cpu_s"] for r in runs]))
    ratio = float(np.median([r["vs_baseline"] for r in runs]))
    rows_new = runs[-1]["score"]["rows"]
    rows_old = runs[-1]["score_baseline"]["rows"]
    peak_base = max(r["score_baseline"]["peak_mb"] for r in runs)
    per_row = float(np.median([r["per_row"] for r in runs]))
    speedup = float(np.median([r["speedup"] for r in runs]))
    peak = max(max(r["validate"]["peak_mb"], r["score"]["peak_mb"], r["score_by"]["peak_mb"]) for r in runs)
    reference = per_row * n_rows
    load = os.getloadavg()[0]
    print(json.dumps({"rows": n_rows, "load_1min": load, "validate_s": v, "score_s": s, "score_by_s": s_by,
                      "peak_mb": peak,
                      "score_baseline_s": b, "score_vs_baseline": ratio, "score_cpu_s": s_cpu,
                      "score_baseline_cpu_s": b_cpu, "baseline_ref": args.baseline_ref,
                      "summary_rows": rows_new, "summary_rows_baseline": rows_old, "peak_mb_baseline": peak_base,
                      "jsonschema_us_per_row": per_row * 1e6, "jsonschema_extrapolated_s": reference,
                      "speedup": speedup, "runs": runs}, indent=2))
    cpu = os.cpu_count()
    s_target, m_target = f"< 5 s {_met(s < 5)}", f"< 1024 MB {_met(peak < 1024)}"
    by_target = f"< 5 s {_met(s_by < 5)}"
    print(f"""
| measurement ({n_rows:,} rows, {cpu} CPUs, load {load:.1f}, median of {args.repeats}) | value | target |
|---|---|---|
| `hint_eval.validate` (CSV read + every check) | {v:.2f} s | |
| `hint_eval.score` (validation included) all metrics, B={args.bootstrap} ({rows_new:,} rows) | {s:.2f} s | {s_target} |
| its CPU time (user + system, all threads; steadier than wall time on a shared machine) | {s_cpu:.2f} s | |
| the same with `by=["pause", "speed"]` ({rows_by:,} summary + slice rows) | {s_by:.2f} s | {by_target} |
| the same as the first on the baseline scoring (`{args.baseline_ref[:7]}`, {rows_old:,} rows) | {b:.2f} s | |
| its CPU time | {b_cpu:.2f} s | |
| scoring with every metric / the baseline (median of per-repeat ratios) | {ratio:.2f}x | |
| peak memory (VmHWM of the job's process; the baseline: {peak_base:.0f} MB) | {peak:.0f} MB | {m_target} |
| jsonschema row by row ({args.sample:,}-row sample, extrapolated) | {reference:.1f} s ({per_row * 1e6:.1f} us/row) | |
| validation speed-up over row-by-row jsonschema (median ratio) | {speedup:.0f}x | >= 20x {_met(speedup >= 20)} |
""")
    return 0 if s < 5 and s_by < 5 and peak < 1024 and speedup >= 20 else 1


if __name__ == "__main__":
    sys.exit(main())
