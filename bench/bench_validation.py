"""Benchmark validation with the size limits and the public-only mode (issue 20) against the code before them.

Uses bench_eval.py's cached synthetic release at the 1.0 test-set size (100 test episodes per
class x 600 frames) and its complete random submission (540,000 rows), written here also as
.csv.gz and .parquet, and measures in fresh child processes (peak memory is the job's alone):

- ``validate`` (full release, trigger-aware) and ``validate public`` (public-only, the board's
  mode) on today's code, and ``validate`` on ``--baseline-ref`` (default: main before issue 20),
  extracted with ``git archive`` and imported from there; interleaved per repeat, medians and
  the median of per-repeat ratios reported;
- the attack files of issue 20 (a 10,000,000-row zstd Parquet, a .csv.gz that inflates to
  about 290 MB, a 50,000-column CSV) on today's code: time to the refusal and peak memory;
  ``--baseline-bombs`` runs the first two on the baseline code too (it reads them whole: a few
  GB of memory), the wide CSV never (its quadratic column check ran 81 s on the board).

Prints JSON and a Markdown block for docs/benchmarks.md, wall and CPU time (CPU is steadier on
a shared machine). Target (issue 11): validation of the 540,000 rows well inside the 5 s scoring
budget, and no slower than before the limits (exit 1 if its CPU time is 5 s or more, or 1.25x
the baseline's).
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_eval import build, extract_baseline  # noqa: E402  (bench/ is not a package)

BASELINE_REF = "11fe0df"
"""main just before issue 20's validation changes: the validation they are compared against."""

CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import hint_eval
from hint_eval.errors import SubmissionError
assert hint_eval.__file__.startswith(sys.argv[4]), (hint_eval.__file__, sys.argv[4])  # the code meant to be timed
job, path, data = sys.argv[1], sys.argv[2], sys.argv[3]
t1, c1 = time.perf_counter(), time.process_time()
try:
    if job == "public":
        from hint_eval.submission.validation import validate_public
        outcome = f"valid, {validate_public(path, data=data).rows:,} rows"
    else:
        outcome = f"valid, {hint_eval.validate(path, data=data).rows:,} rows"
except SubmissionError as exc:
    outcome = "invalid: " + ", ".join(sorted(exc.counts)) if exc.counts else "invalid: " + exc.problems[0].rule
t2, c2 = time.perf_counter(), time.process_time()
hwm = next(line for line in open("/proc/self/status") if line.startswith("VmHWM"))
print(json.dumps({"import_s": t1 - t0, "job_s": t2 - t1, "cpu_s": c2 - c1, "outcome": outcome,
                  "peak_mb": int(hwm.split()[1]) / 1024}))
"""


def child(job: str, path: Path, release: Path, code: Path = ROOT) -> dict:
    """Run one validation in a fresh interpreter whose ``hint_eval`` is imported from ``code``."""
    out = subprocess.run([sys.executable, "-c", CHILD, job, str(path), str(release), str(code)], check=True,
                         capture_output=True, text=True, cwd=code)
    return json.loads(out.stdout.strip().splitlines()[-1])


def formats(csv: Path) -> dict[str, Path]:
    """The complete submission as .csv, .csv.gz and .parquet (written once, beside the CSV)."""
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    out = {"csv": csv, "csv.gz": csv.with_suffix(".csv.gz"), "parquet": csv.with_suffix(".parquet")}
    if not out["csv.gz"].is_file():
        out["csv.gz"].write_bytes(gzip.compress(csv.read_bytes(), compresslevel=6))
    if not out["parquet"].is_file():
        pq.write_table(pacsv.read_csv(csv), out["parquet"], compression="zstd")
    return out


def bombs(cache: Path, episode: str) -> dict[str, Path]:
    """Issue 20's attack files: 10 M Parquet rows, a gzip CSV of about 290 MB, a 50,000-column CSV."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = {"parquet 10M rows": cache / "bomb-rows.parquet", "csv.gz 290 MB": cache / "bomb.csv.gz",
           "csv 50,000 columns": cache / "bomb-wide.csv"}
    if not out["parquet 10M rows"].is_file():
        n = 1_000_000
        chunk = pa.table({"episode_id": pa.array([episode] * n).dictionary_encode(), "frame": np.zeros(n, np.int64),
                          "noise": np.zeros(n), "p_adversarial": np.full(n, 0.2), "p_collaborative": np.full(n, 0.3),
                          "p_neutral": np.full(n, 0.5)})
        with pq.ParquetWriter(out["parquet 10M rows"], chunk.schema, compression="zstd") as writer:
            for _ in range(10):
                writer.write_table(chunk)
    if not out["csv.gz 290 MB"].is_file():
        line = f"{episode},0,0.0,0.2,0.3,0.5\n".encode()
        block = line * ((8 << 20) // len(line))
        with gzip.open(out["csv.gz 290 MB"], "wb", compresslevel=9) as handle:
            handle.write(b"episode_id,frame,noise,p_adversarial,p_collaborative,p_neutral\n")
            written = 0
            while written < 290_000_000:
                handle.write(block)
                written += len(block)
    if not out["csv 50,000 columns"].is_file():
        columns = 50_000
        out["csv 50,000 columns"].write_text(",".join(f"c{i}" for i in range(columns)) + "\n"
                                             + ",".join("0" * columns) + "\n")
    return out


def _median(values: list[float]) -> float:
    import numpy as np

    return float(np.median(values))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "hint-bench-eval-cache")
    parser.add_argument("--per-class", type=int, default=100)
    parser.add_argument("--frames", type=int, default=600)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--baseline-ref", default=BASELINE_REF, help="git revision whose validation is the reference")
    parser.add_argument("--baseline-bombs", action="store_true", help="also feed the Parquet and gzip bombs to the "
                        "baseline (it reads them whole: a few GB of memory)")
    args = parser.parse_args()
    args.cache.mkdir(parents=True, exist_ok=True)
    csv = build(args.cache, args.per_class, args.frames)
    release = args.cache / "hint-bench-eval"
    files = formats(csv)
    baseline = extract_baseline(args.baseline_ref, Path(tempfile.mkdtemp(prefix="hint-bench-baseline-")))

    runs: dict[str, list[dict]] = {}
    for _ in range(args.repeats):  # interleaved, so each ratio compares runs made side by side
        for name, path in files.items():
            new, public, old = (child("validate", path, release), child("public", path, release),
                                child("validate", path, release, code=baseline))
            runs.setdefault(name, []).append({"new": new, "public": public, "baseline": old,
                                              "ratio": new["job_s"] / old["job_s"],
                                              "public_ratio": public["job_s"] / old["job_s"],
                                              "cpu_ratio": new["cpu_s"] / old["cpu_s"],
                                              "public_cpu_ratio": public["cpu_s"] / old["cpu_s"]})
    from hint_eval.submission.testset import load_testset

    attack = {}
    for name, path in bombs(args.cache, str(load_testset(release).episodes[0])).items():
        attack[name] = {"size_bytes": path.stat().st_size, "public": child("public", path, release)}
        if args.baseline_bombs and "columns" not in name:
            attack[name]["baseline"] = child("validate", path, release, code=baseline)

    load = os.getloadavg()[0]
    print(json.dumps({"load_1min": load, "baseline_ref": args.baseline_ref, "runs": runs, "attack": attack},
                     indent=2))
    rows = runs["csv"][0]["new"]["outcome"]
    print(f"\n| {rows} ({os.cpu_count()} CPUs, load {load:.1f}, median of {args.repeats}): wall / CPU | before "
          f"(`{args.baseline_ref[:7]}`) | after: validate | after: public | after / before (wall, CPU) | "
          "public / before (wall, CPU) |\n|---|---|---|---|---|---|")
    worst = 0.0
    for name, rs in runs.items():
        shown = {}
        for k in ("baseline", "new", "public"):
            wall, cpu = _median([r[k]["job_s"] for r in rs]), _median([r[k]["cpu_s"] for r in rs])
            shown[k] = f"{wall:.2f} / {cpu:.2f} s ({max(r[k]['peak_mb'] for r in rs):.0f} MB)"
        ratios = {k: _median([r[k] for r in rs]) for k in ("ratio", "cpu_ratio", "public_ratio", "public_cpu_ratio")}
        worst = max(worst, ratios["cpu_ratio"], ratios["public_cpu_ratio"])
        print(f"| `.{name}` | {shown['baseline']} | {shown['new']} | {shown['public']} | {ratios['ratio']:.2f}x, "
              f"{ratios['cpu_ratio']:.2f}x | {ratios['public_ratio']:.2f}x, {ratios['public_cpu_ratio']:.2f}x |")
    print("\n| attack file (issue 20) | size | after (public): outcome, wall / CPU, peak | before |\n|---|---|---|---|")
    for name, a in attack.items():
        p = a["public"]
        old = a.get("baseline")
        before = (f"{old['outcome']}, {old['job_s']:.2f} / {old['cpu_s']:.2f} s, {old['peak_mb']:.0f} MB" if old
                  else "not run")
        print(f"| {name} | {a['size_bytes']:,} bytes | {p['outcome']}, {p['job_s']:.2f} / {p['cpu_s']:.2f} s, "
              f"{p['peak_mb']:.0f} MB | {before} |")
    slowest = max(_median([r["new"]["cpu_s"] for r in rs]) for rs in runs.values())
    return 0 if slowest < 5 and worst < 1.25 else 1


if __name__ == "__main__":
    sys.exit(main())
