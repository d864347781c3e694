"""How long the test suite takes, in one process against ``make test``'s two: ``python bench/bench_suite.py``.

Runs the whole suite of this checkout twice in the same window, one pytest process (the
reference) and then pytest-xdist's processes as ``make test`` runs them (``-n 2 --dist loadfile
--no-loadscope-reorder``, the order of tests/conftest.py), and reports for each the wall time,
the CPU time of pytest and every process it waited for (user + system), the tests that passed
and failed, and the load average before and after (on a shared machine the wall time follows the
load; the CPU time much less). ``--fresh`` instead clones this checkout's HEAD into a temporary
folder and times ``make test`` there: the virtual environment, the system packages check and the
suite, as CI runs it.

Prints a Markdown block for docs/benchmarks.md ("Test suite").
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PARALLEL = ["-n", "2", "--dist", "loadfile", "--no-loadscope-reorder"]
"""pytest's options in ``make test`` (Makefile, TEST_WORKERS=2)."""


def machine() -> str:
    """The CPU model (``lscpu``'s 'Model name') and the number of logical cores."""
    try:
        lines = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout.splitlines()
        name = next(line.split(":", 1)[1].strip() for line in lines if line.startswith("Model name"))
    except (OSError, subprocess.CalledProcessError, StopIteration):
        name = platform.processor() or platform.machine()
    return f"{name}, {os.cpu_count()} logical cores"


def load() -> str:
    """The 1-minute load average, as ``uptime`` shows it."""
    return f"{os.getloadavg()[0]:.2f}"


def timed(cmd: list[str], cwd: Path, env: dict[str, str] | None = None) -> dict:
    """Run ``cmd``; its wall seconds, the CPU seconds of it and its waited-for children, exit code, loads."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start_load, start = load(), time.perf_counter()
    done = subprocess.run(cmd, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {"wall": wall, "cpu": cpu, "rc": done.returncode, "load": (start_load, load()), "stderr": done.stderr}


def outcome(junit: Path) -> str:
    """``N passed, M failed`` from a JUnit XML report."""
    suite = ET.parse(junit).getroot()
    suite = suite if suite.tag == "testsuite" else suite.find("testsuite")
    tests, failed = int(suite.get("tests", 0)), int(suite.get("failures", 0)) + int(suite.get("errors", 0))
    skipped = int(suite.get("skipped", 0))
    return f"{tests - failed - skipped} passed, {failed} failed" + (f", {skipped} skipped" if skipped else "")


def suite(options: list[str], reports: Path, name: str) -> dict:
    """The whole suite with pytest ``options``, from this checkout; its JUnit report goes to ``reports``."""
    junit = reports / f"{name}.xml"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    result = timed([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", f"--junitxml={junit}",
                    *options], ROOT, env)
    result["outcome"] = outcome(junit) if junit.is_file() else f"no report (exit {result['rc']})"
    return result


def fresh(tmp: Path) -> dict:
    """``make test`` in a fresh clone of this checkout's HEAD (its .venv built from nothing)."""
    clone = tmp / "clone"
    subprocess.run(["git", "clone", "--quiet", "--no-hardlinks", str(ROOT), str(clone)], check=True)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    result = timed(["make", "test"], clone, env)
    result["outcome"] = f"make test exit {result['rc']}"
    return result


def row(label: str, r: dict) -> str:
    return (f"| {label} | {r['wall'] / 60:.1f} min | {r['cpu'] / 60:.1f} min | {r['outcome']} | "
            f"{r['load'][0]} / {r['load'][1]} |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fresh", action="store_true", help="time 'make test' in a fresh clone instead")
    parser.add_argument("--reports", type=Path, default=None, help="keep the runs' JUnit XML reports in this folder")
    args = parser.parse_args()
    print(f"## Test suite (bench/bench_suite.py)\n\nMachine: {machine()}; {time.strftime('%Y-%m-%d %H:%M %Z')}.\n")
    print("| run | wall | CPU (user + sys) | tests | load before / after |")
    print("|---|---:|---:|---|---|")
    with tempfile.TemporaryDirectory(prefix="hint-bench-suite-") as name:
        tmp = Path(name)
        if args.fresh:
            print(row("`make test` in a fresh clone (venv, install, suite)", fresh(tmp)), flush=True)
            return 0
        reports = args.reports or tmp
        reports.mkdir(parents=True, exist_ok=True)
        one = suite(["-p", "no:xdist"], reports, "one")
        print(row("one process (reference)", one), flush=True)
        two = suite(PARALLEL, reports, "two")
        print(row("`make test`'s " + " ".join(PARALLEL), two), flush=True)
    print(f"\nOne process / two: {one['wall'] / two['wall']:.2f}x in wall time, "
          f"{one['cpu'] / two['cpu']:.2f}x in CPU time.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
