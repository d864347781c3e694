"""Time the dataset release writer (``hint-gen dataset``) and its peak memory.

Builds ``mini`` with one worker (the reference) and with all cores, a mini-sized ``3.0`` (5 training
and 5 test episodes per class: there is no 3.0 preset of mini's size; its gate is skipped as mini's
is) with all cores, then the full ``1.0`` release (600 episodes x 60 s, three noise levels, every
snapshot), the full ``2.0`` release (same counts, the 2.0 world, its shortcut gate included) and the
full ``3.0`` release (same counts, the 3.0 world: one shared controller, a layout per episode, gated)
with all cores, each in a fresh temporary folder and in a child process so that peak memory (max RSS
of the process and of its workers) is measured per build. After each full build the same child times
``hint-data audit`` on it (test snapshots: wall, the ground-truth episodes a 3.0 audit simulates for
its commitment probe timed on their own, CPU with the probe processes, the load around it, and
3.0's 90 s target); 2.0's build time, memory and audit time are reported as ratios against the 1.0
build of the same run, 3.0's against the 2.0 build. Episodes come from the
behaviour recorder with the shipped SAC policies when they exist; otherwise from the same recorder
and physics driven by the scripted stand-in policies (``--episodes scripted-policies``), which the
output says.

Usage: ``python bench/bench_release.py [--skip-full] [--full 2.0 3.0] [--episodes shipped|scripted-policies]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

CHILD = r"""
import functools, json, resource, sys, time
from pathlib import Path
from generator.release import ReleaseOptions, build_release
version, out, workers, source = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
per_class = int(sys.argv[5]) if sys.argv[5] != "-" else None
recorder = None
if source == "scripted-policies":
    from generator.agents.scripted import ScriptedPolicy
    from generator.config import load_world
    from generator.policy_io import policy_names
    from generator.recorder import record_episodes
    from generator.release.versions import preset
    world = load_world(preset(version).config)
    policies = {name: ScriptedPolicy(name, world) for name in policy_names(world)}
    recorder = functools.partial(record_episodes, policies=policies)
t0 = time.perf_counter()
path = build_release(version, out, ReleaseOptions(workers=workers, progress=False, recorder=recorder,
                                                   episodes_per_class=per_class))
wall = time.perf_counter() - t0
manifest = json.loads((path / "manifest.json").read_text())
size = sum(f["size"] for f in manifest["files"])
me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
rss = max(me.ru_maxrss, kids.ru_maxrss)
cpu = me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime
print(json.dumps({"gate": manifest.get("audit_gate"), "wall_s": wall, "cpu_s": cpu, "files": len(manifest["files"]),
                  "bytes": size,
                  "max_rss_mb": rss / 1024,
                  "episodes": 3 * sum(manifest["episodes_per_class"].values()),
                  "tracker_rms_m": manifest["counts"]["tracker_rms_m"]}))
"""

AUDIT_CHILD = r"""
import json, os, resource, sys, time
from generator.release.audit import run
from hint_data.audit import audit_release
truth = [0.0]
simulate = run.audit_truth
def timed(*args, **kwargs):  # the ground-truth episodes a 3.0 audit simulates, timed on their own
    t = time.perf_counter()
    out = simulate(*args, **kwargs)
    truth[0] += time.perf_counter() - t
    return out
run.audit_truth = timed
load = os.getloadavg()[0]
t0 = time.perf_counter()
passed = audit_release(sys.argv[1])["gate"]["passed"]
me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
print(json.dumps({"audit_s": time.perf_counter() - t0, "audit_truth_s": truth[0],
                  "audit_load": [load, os.getloadavg()[0]], "audit_passed": passed,
                  "audit_cpu_s": me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime,
                  "audit_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""
AUDIT_TARGET_S = {"3.0": 90.0}  # issue 19: hint-data audit on 3.0, its 1,500 ground-truth episodes included


def _pss_bytes(pid: str) -> int | None:
    """Proportional set size of ``pid`` (shared pages split between the processes sharing them)."""
    try:
        with open(f"/proc/{pid}/smaps_rollup") as fh:
            for line in fh:
                if line.startswith("Pss:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def _proc_stats() -> dict[int, list[str]]:
    """The fields of /proc/<pid>/stat after the command name, for every live process."""
    stats = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    stats[int(entry)] = fh.read().rsplit(")", 1)[1].split()
            except (OSError, IndexError, ValueError):
                continue
    return stats


def _process_tree(root: int, stats: dict[int, list[str]]) -> set[int]:
    """``root`` and all its descendants, by the parent ids in ``stats`` (see :func:`_proc_stats`)."""
    parent = {pid: int(fields[1]) for pid, fields in stats.items() if len(fields) > 1}
    tree, frontier = {root}, [root]
    while frontier:
        pid = frontier.pop()
        for child, ppid in parent.items():
            if ppid == pid and child not in tree:
                tree.add(child)
                frontier.append(child)
    return tree


def _tree_rss_mb(root: int) -> float:
    """Memory (MB) of process ``root`` and all its descendants, from /proc: the sum of their PSS
    (so pages the forked workers share with the parent count once), or of their RSS where PSS is
    not available."""
    total = 0
    for pid in _process_tree(root, _proc_stats()):
        pss = _pss_bytes(str(pid))
        if pss is None:
            try:
                with open(f"/proc/{pid}/statm") as fh:
                    pss = int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
            except (OSError, IndexError, ValueError):
                pss = 0
        total += pss
    return total / 2**20


def run(version: str, workers: int, source: str, audit: bool = False, per_class: int | None = None) -> dict:
    """Build ``version`` (``per_class`` episodes per class and split, default the preset's) in a child process;
    return its timing and size figures and the peak tree memory."""
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.Popen([sys.executable, "-c", CHILD, version, tmp, str(workers), source,
                                 "-" if per_class is None else str(per_class)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        peak = 0.0
        while proc.poll() is None:
            peak = max(peak, _tree_rss_mb(proc.pid))
            time.sleep(0.2)
        stdout, stderr = proc.communicate()
        if proc.returncode != 0:
            raise SystemExit(f"build of {version} failed:\n{stderr}")
        result = json.loads(stdout.strip().splitlines()[-1])
        result["tree_rss_mb"] = peak
        if audit:  # in a child of its own, so the build's peak memory is the build's
            done = subprocess.run([sys.executable, "-c", AUDIT_CHILD, f"{tmp}/hint-{version}"], capture_output=True,
                                  text=True, check=False)
            if done.returncode != 0:
                raise SystemExit(f"hint-data audit of {version} failed:\n{done.stderr}")
            result.update(json.loads(done.stdout.strip().splitlines()[-1]))
    return result


def _audit_line(r: dict, reference_wall_s: float, version: str = "") -> str:
    """One audit's figures: wall (and its share of the build's wall), the ground truth it simulated, CPU of
    the audit and its probe processes, memory, the load around it, the target where there is one."""
    target = AUDIT_TARGET_S.get(version)
    return (f"{r['audit_s']:.1f} s wall ({r['audit_s'] / reference_wall_s:.2f} of its build; ground truth "
            f"{r['audit_truth_s']:.1f} s), {r['audit_cpu_s']:.1f} CPU s with its probe processes, "
            f"{r['audit_rss_mb']:.0f} MB peak, load {r['audit_load'][0]:.1f} -> {r['audit_load'][1]:.1f}, probes "
            f"{'pass' if r['audit_passed'] else 'find a shortcut'}"
            + ("" if target is None else f"; target {target:.0f} s: {'met' if r['audit_s'] <= target else 'missed'}"))


def main() -> int:
    """Run the builds and print a markdown summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-full", action="store_true", help="only time mini and the mini-sized 3.0")
    parser.add_argument("--full", nargs="+", default=["1.0", "2.0", "3.0"], choices=("1.0", "2.0", "3.0"),
                        help="the full releases to build (default all three)")
    parser.add_argument("--episodes", choices=("auto", "shipped", "scripted-policies"), default="auto")
    args = parser.parse_args()
    source = args.episodes
    if source == "auto":
        from generator.episodes import INTENTS
        from generator.policy_io import policy_paths

        shipped = all(policy_paths(i)["zip"].is_file() for i in INTENTS)
        source = "shipped" if shipped else "scripted-policies"
    cores = os.cpu_count() or 1
    print(f"machine: {cores} cores, load average before {os.getloadavg()[0]:.1f}; episodes from the recorder "
          f"with {source} policies")
    rows = []
    ref = run("mini", 1, source)
    rows.append(("mini", 1, ref))
    rows.append(("mini", cores, run("mini", cores, source)))
    rows.append(("3.0 (5 + 5 per class)", cores, run("3.0", cores, source, per_class=5)))
    if not args.skip_full:
        for version in args.full:
            rows.append((version, cores, run(version, cores, source, audit=True)))
    print("| release | workers | episodes | wall s | CPU s (all processes) | wall / mini x1 wall | "
          "real-time collection / wall | files | MB | peak memory MB (PSS, all processes) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for version, workers, r in rows:
        real = r["episodes"] * 60.0
        print(f"| {version} | {workers} | {r['episodes']} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | "
              f"{r['wall_s'] / ref['wall_s']:.2f} | "
              f"{real / r['wall_s']:.0f}x | {r['files']} | {r['bytes'] / 1e6:.0f} | {r['tree_rss_mb']:.0f} |")
    print(f"load average after: {os.getloadavg()[0]:.1f} (other processes share these cores)")
    for version, workers, r in rows:
        print(f"tracker RMS ({version}, workers {workers}): {json.dumps(r['tracker_rms_m'])}")
    full = {version: r for version, _, r in rows if version in ("1.0", "2.0", "3.0")}
    for new, old in (("2.0", "1.0"), ("3.0", "2.0")):
        if new in full and old in full:
            a, b = full[old], full[new]
            print(f"\n{new} / {old} (same run): build wall {b['wall_s'] / a['wall_s']:.2f}, peak memory "
                  f"{b['tree_rss_mb'] / a['tree_rss_mb']:.2f} ({new}'s build includes its shortcut gate: {b['gate']})")
    for version, r in full.items():
        print(f"hint-data audit {version}: {_audit_line(r, r['wall_s'], version)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
