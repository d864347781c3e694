"""Size of the core install against the full one: ``python bench/bench_install.py``.

Builds the wheel of this checkout, installs it with the constraints file into a fresh venv
without extras (the core install), and reports the venv's size, the largest packages, and
whether any heavy package slipped in. The reference in the same run is this checkout's
``.venv`` (``.[all,dev]``, what ``make`` installs).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("torch", "pymunk", "stable_baselines3", "gymnasium", "onnxruntime", "onnx", "sklearn", "ray", "fastapi")


def folder_bytes(path: Path) -> int:
    """Bytes of the regular files under ``path`` (links not followed)."""
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file() and not p.is_symlink())


def site_packages(env: Path) -> Path:
    return next(env.glob("lib/python3*/site-packages"))


def largest(env: Path, n: int = 8) -> list[tuple[str, int]]:
    sizes = [(p.name, folder_bytes(p)) for p in site_packages(env).iterdir() if p.is_dir()]
    return sorted(sizes, key=lambda kv: -kv[1])[:n]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", type=Path, default=ROOT / ".venv", help="a full install to compare with")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation", "-w",
                        str(tmp / "wheel"), str(ROOT)], check=True, capture_output=True)
        wheel = next((tmp / "wheel").glob("hint_bench-*.whl"))
        venv.create(tmp / "core", with_pip=True)
        subprocess.run([str(tmp / "core" / "bin" / "python"), "-m", "pip", "install", "--quiet", "-c",
                        str(ROOT / "constraints.txt"), str(wheel)], check=True, capture_output=True)
        seconds = time.perf_counter() - start
        core = folder_bytes(tmp / "core")
        core_site = folder_bytes(site_packages(tmp / "core"))
        tools = sum(folder_bytes(p) for p in site_packages(tmp / "core").iterdir()
                    if p.is_dir() and p.name.split("-")[0] in ("pip", "setuptools", "_distutils_hack", "pkg_resources"))
        found = subprocess.run([str(tmp / "core" / "bin" / "python"), "-c",
                                "import importlib.util, sys; print(' '.join(m for m in sys.argv[1:] "
                                "if importlib.util.find_spec(m)))", *HEAVY], capture_output=True, text=True,
                               check=True, cwd="/").stdout.split()
        print(f"core install: {core / 1e6:.0f} MB venv, {core_site / 1e6:.0f} MB site-packages "
              f"({tools / 1e6:.0f} MB of it pip/setuptools), built and installed in {seconds:.0f} s")
        print("  largest:", ", ".join(f"{name} {size / 1e6:.0f} MB" for name, size in largest(tmp / "core")))
        print("  heavy packages present:", ", ".join(found) if found else "none")
        if args.reference.is_dir():
            full = folder_bytes(args.reference)
            print(f"reference {args.reference}: {full / 1e6:.0f} MB; core / full = {core / full:.2f}")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
