"""Release builds at scale: episodes per second of the local workers and of Ray, and peak memory.

Builds the release at 1x, 4x and 10x the 2.0 size (100 training + 100 test episodes per class,
so 600, 2,400 and 6,000 episodes of 60 s) with ``--executor local`` and ``--executor ray`` on
the same cores, each in a fresh child process and folder, and reports for each build: wall time,
episodes per second, the Ray start-up (timed on its own: the child starts Ray, then builds), the
CPU seconds of the writer (the parent process) and of the whole process tree, and the peak memory
of the whole process tree (sum of PSS, sampled every 0.2 s; ``bench_release._tree_rss_mb``).
Targets: Ray at least 0.8x the local episodes per second at the same core count; the 10x build's
peak memory within 1.5x of the 1x build's. Both builds of a size must give the same manifest
(byte-identical releases). Episodes come from the recorder with the shipped policies of 2.0 when
they are there, else of 1.0 (same counts), which the output says. The shortcut audit that a 2.0
build runs after writing (its gate) is replaced by a no-op in the child: it is a separate step, not
generation, and its time and memory are not measured here.

Usage: ``python bench/bench_scale.py [--sizes 1 4 10] [--executors local ray] [--budget-s 1800]``.
A build that would not fit in what is left of ``--budget-s`` (estimated from the last build's rate)
is skipped and reported as such.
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_release import _proc_stats, _process_tree, _tree_rss_mb  # the /proc helpers of the release benchmark

BASE_PER_CLASS = 100  # the 2.0 size: 100 training and 100 test episodes per class

CHILD = r"""
import hashlib, json, logging, resource, sys, time
from pathlib import Path
version, out, executor = sys.argv[1], Path(sys.argv[2]), sys.argv[5]
per_class, workers = int(sys.argv[3]), int(sys.argv[4])
ray_start = 0.0
t0 = time.perf_counter()
if executor == "ray":
    import ray
    from generator.release.build.ray_executor import LOCAL_SYSTEM_CONFIG  # workers at the local executor's priority
    ray.init(num_cpus=workers, include_dashboard=False, logging_level=logging.WARNING, configure_logging=False,
             _system_config=LOCAL_SYSTEM_CONFIG)
    ray_start = time.perf_counter() - t0
from generator.release import ReleaseOptions, build_release
from generator.release.build import writer
# The shortcut audit a 2.0 build runs after writing (its gate, issue 10) is not what is measured here:
# replaced by a no-op in this child only, so the figures are simulation and writing.
writer.audit_build = lambda root, plan, progress: ("", {}, None)
path = build_release(version, out, ReleaseOptions(episodes_per_class=per_class, workers=workers, progress=False,
                                                  executor=executor, gate=False))
wall = time.perf_counter() - t0
if executor == "ray":
    ray.shutdown()
me = resource.getrusage(resource.RUSAGE_SELF)
manifest = (path / "manifest.json").read_bytes()
print(json.dumps({"wall_s": wall, "ray_start_s": ray_start, "parent_cpu_s": me.ru_utime + me.ru_stime,
                  "episodes": 3 * 2 * per_class, "manifest_sha256": hashlib.sha256(manifest).hexdigest(),
                  "bytes": sum(f["size"] for f in json.loads(manifest)["files"])}))
"""


def _tree_cpu_s(root: int, seen: dict[int, float]) -> None:
    """Update ``seen`` with the CPU seconds (user + system) of ``root`` and its descendants, from /proc."""
    tick = os.sysconf("SC_CLK_TCK")
    stats = _proc_stats()
    for pid in _process_tree(root, stats):
        fields = stats.get(pid)
        if fields is not None and len(fields) > 12:
            seen[pid] = max(seen.get(pid, 0.0), (int(fields[11]) + int(fields[12])) / tick)


def run(version: str, per_class: int, workers: int, executor: str, scratch: Path) -> dict:
    """One build in a child process; its figures plus the sampled peak PSS and CPU of its process tree."""
    with tempfile.TemporaryDirectory(dir=scratch) as tmp:
        proc = subprocess.Popen(["nice", "-n", "10", sys.executable, "-c", CHILD, version, tmp, str(per_class),
                                 str(workers), executor], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        peak, cpu = 0.0, {}
        while proc.poll() is None:
            peak = max(peak, _tree_rss_mb(proc.pid))
            _tree_cpu_s(proc.pid, cpu)
            time.sleep(0.2)
        stdout, stderr = proc.communicate()
    if proc.returncode != 0:
        raise SystemExit(f"{executor} build of {per_class} per class failed:\n{stderr[-3000:]}")
    result = json.loads(stdout.strip().splitlines()[-1])
    result.update(peak_pss_mb=peak, tree_cpu_s=sum(cpu.values()))
    return result


def main() -> int:
    """Run the builds and print markdown tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 4, 10], help="multiples of the 2.0 size")
    parser.add_argument("--executors", nargs="+", default=["local", "ray"], choices=["local", "ray"])
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--version", default="auto", help="release version to build (auto: 2.0 if its policies "
                                                          "are shipped, else 1.0)")
    parser.add_argument("--base", type=int, default=BASE_PER_CLASS, help="episodes per class of size 1x")
    parser.add_argument("--budget-s", type=float, default=1800.0, help="skip builds that would not fit")
    parser.add_argument("--scratch", type=Path, default=Path(tempfile.gettempdir()))
    args = parser.parse_args()
    version = args.version
    if version == "auto":
        from generator.episodes import INTENTS
        from generator.policy_io import policy_paths, world_policy_dir

        shipped = all(policy_paths(i, world_policy_dir("2.0"))["zip"].is_file() for i in INTENTS)
        version = "2.0" if shipped else "1.0"
    print(f"machine: {os.cpu_count()} cores, {args.workers} workers, load average before "
          f"{os.getloadavg()[0]:.1f}; release {version} with its shipped policies, shortcut audit not run; sizes x "
          f"{args.base} episodes per class")
    start = time.perf_counter()
    rows, rate = [], None
    for size in args.sizes:
        for executor in args.executors:
            per_class = size * args.base
            left = args.budget_s - (time.perf_counter() - start)
            estimate = 6 * per_class / rate if rate else 0.0
            if estimate > left:
                print(f"skipped: {size}x with {executor} (estimated {estimate:.0f} s, {left:.0f} s of the budget left)")
                rows.append((size, executor, None))
                continue
            r = run(version, per_class, args.workers, executor, args.scratch)
            rate = r["episodes"] / r["wall_s"]
            rows.append((size, executor, r))
            print(f"done: {size}x {executor}: {json.dumps(r)}", flush=True)
    print("\n| size | executor | episodes | wall s | episodes/s | Ray start s | episodes/s after start | "
          "writer CPU s | tree CPU s (sampled) | peak PSS MB | GB written |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for size, executor, r in rows:
        if r is None:
            print(f"| {size}x | {executor} | skipped (did not fit the budget) |  |  |  |  |  |  |  |  |")
            continue
        after = r["episodes"] / (r["wall_s"] - r["ray_start_s"])
        print(f"| {size}x | {executor} | {r['episodes']} | {r['wall_s']:.1f} | {r['episodes'] / r['wall_s']:.1f} | "
              f"{r['ray_start_s']:.1f} | {after:.1f} | {r['parent_cpu_s']:.1f} | {r['tree_cpu_s']:.1f} | "
              f"{r['peak_pss_mb']:.0f} | {r['bytes'] / 1e9:.2f} |")
    done = {(s, e): r for s, e, r in rows if r is not None}
    print()
    for size in args.sizes:
        local, ray = done.get((size, "local")), done.get((size, "ray"))
        if local and ray:
            same = "identical manifests" if local["manifest_sha256"] == ray["manifest_sha256"] else "MANIFESTS DIFFER"
            print(f"{size}x: Ray / local episodes per second = "
                  f"{(ray['episodes'] / ray['wall_s']) / (local['episodes'] / local['wall_s']):.2f} "
                  f"(target >= 0.8); {same}")
    for executor in args.executors:
        first, last = done.get((args.sizes[0], executor)), done.get((args.sizes[-1], executor))
        if first and last and first is not last:
            print(f"{executor}: peak PSS {args.sizes[-1]}x / {args.sizes[0]}x = "
                  f"{last['peak_pss_mb'] / first['peak_pss_mb']:.2f} (target <= 1.5)")
    for size, executor, r in rows:
        if r is not None and executor == "local":
            workers_cpu = max(r["tree_cpu_s"] - r["parent_cpu_s"], 1e-9)
            print(f"{size}x local: {r['episodes'] / workers_cpu:.1f} episodes per worker CPU-second, writer "
                  f"{r['episodes'] / r['parent_cpu_s']:.0f} episodes per writer CPU-second")
    print(f"load average after: {os.getloadavg()[0]:.1f} (other processes share these cores)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
