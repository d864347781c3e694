"""Data access timings: verify, loaders, safe snapshot loading, pack, public export, local download.

Each figure is the best of ``--repeat`` runs and is set against a plain reference measured in
the same run on the same files (raw read + sha256, plain pyarrow reads, plain ``pickle.loads``,
``shutil.copyfile``), so the ratio is the cost of what hint_data adds. The release is written by
the generator's real release writer with its scripted behaviour stand-in (the layout, file sizes
and snapshot count are the real ones; only the motion differs).

    .venv/bin/python bench/bench_data.py                          # the 'mini' preset
    .venv/bin/python bench/bench_data.py --episodes-per-class 100  # release-1.0 counts
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import http.server
import pickle
import shutil
import tempfile
import threading
import time
import urllib.request
from collections.abc import Callable
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq

import hint_data
from hint_data.download import download
from hint_data.public import export_public, pack
from hint_data.snapshots import decode_snapshot

TARGETS = {  # ratio to the reference that we aim to stay under
    "verify": 1.3,
    "load_train": 1.5,
    "load_test_inputs": 1.5,
    "snapshots": 3.0,
    "snapshot_file": 3.0,
    "download": 3.0,
}


def best(func: Callable[[], object], repeat: int) -> float:
    """Best wall time of ``repeat`` calls, in seconds."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return min(times)


def paired(ours: Callable[[], object], reference: Callable[[], object], repeat: int) -> tuple[float, float]:
    """Best times of ``ours`` and ``reference``, measured alternately so that load from other jobs hits both."""
    ours(), reference()  # warm caches and imports
    a, b = [], []
    for _ in range(repeat):
        a.append(best(ours, 1))
        b.append(best(reference, 1))
    return min(a), min(b)


def _hash_all(root: Path) -> None:
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        hashlib.sha256(path.read_bytes()).hexdigest()


def _plain_tables(root: Path, *names: str) -> None:
    for name in names:
        pq.read_table(root / name).to_pandas(types_mapper=pd.ArrowDtype)


def _plain_snapshots(paths: list[Path]) -> None:
    for path in paths:
        pickle.loads(path.read_bytes())


def _safe_snapshots(paths: list[Path], digests: dict[Path, str]) -> None:
    """What load_snapshot does per file once the manifest is open: read, sha256 check, restricted load, schema."""
    for path in paths:
        data = path.read_bytes()
        if hashlib.sha256(data).hexdigest() != digests[path]:
            raise AssertionError(path)
        decode_snapshot(data, str(path))


def _plain_download(url: str, dest: Path) -> None:
    with urllib.request.urlopen(url) as response, open(dest, "wb") as out:
        shutil.copyfileobj(response, out, 1 << 16)


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:
        pass


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes-per-class", type=int, default=None, help="override the mini preset counts")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    import torch

    torch.set_num_threads(1)
    from generator.release import ReleaseOptions, build_release
    from generator.release.build.scripted import scripted_episodes

    with tempfile.TemporaryDirectory(prefix="bench-data-") as tmp:
        tmp_path = Path(tmp)
        start = time.perf_counter()
        root = build_release("mini", tmp_path, ReleaseOptions(episodes_per_class=args.episodes_per_class, workers=1,
                                                              progress=False, recorder=scripted_episodes))
        build_s = time.perf_counter() - start
        files = [p for p in root.rglob("*") if p.is_file()]
        total = sum(p.stat().st_size for p in files)
        snaps = sorted((root / "test/noise-0.00/triggers").rglob("*.pkl"))
        print(f"release: {len(files)} files, {total / 1e6:.1f} MB, {len(snaps)} snapshots per noise level "
              f"(built in {build_s:.1f} s)")

        rows: list[tuple[str, float, float, str]] = []
        rows.append(("verify (sha256 of every file + manifest checks)",
                     *paired(lambda: hint_data.verify(root), lambda: _hash_all(root), args.repeat),
                     "read + sha256 of every file"))
        rows.append(("load_train(modality='both', split='train')",
                     *paired(lambda: hint_data.load_train(root, "both", "train"),
                             lambda: _plain_tables(root, "train/lidar.parquet", "train/skeleton.parquet"), args.repeat),
                     "pyarrow read of both files, no filter or join"))
        rows.append(("load_test_inputs(noise=0.05, modality='both')",
                     *paired(lambda: hint_data.load_test_inputs(root, 0.05, "both"),
                             lambda: _plain_tables(root, "test/noise-0.05/lidar.parquet",
                                                   "test/noise-0.05/skeleton.parquet"), args.repeat),
                     "pyarrow read of both files, no join"))
        rows.append(("iter_snapshots(noise=0.0), all (sha256 + restricted unpickler + schema check)",
                     *paired(lambda: sum(1 for _ in hint_data.iter_snapshots(root, 0.0)),
                             functools.partial(_plain_snapshots, snaps), args.repeat),
                     "plain pickle.loads of each file"))
        release = hint_data.open_release(root)
        digests = {p: release.file_index[p.relative_to(root).as_posix()]["sha256"] for p in snaps}
        rows.append(("per snapshot file: read + sha256 + restricted unpickler + schema check",
                     *paired(functools.partial(_safe_snapshots, snaps, digests),
                             functools.partial(_plain_snapshots, snaps), args.repeat),
                     "read + plain pickle.loads"))

        dist = tmp_path / "dist"
        pack_s = best(lambda: pack(root, dist), 1)
        archive = dist / f"hint-{hint_data.open_release(root).version}.tar.gz"
        export_s = best(lambda: export_public(root, tmp_path / f"public-{time.monotonic_ns()}"), 1)

        handler = functools.partial(_Quiet, directory=str(dist))
        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
        thread.start()
        sha = hashlib.sha256(archive.read_bytes()).hexdigest()
        url = f"http://127.0.0.1:{server.server_address[1]}/{archive.name}"
        dl_s, plain_s = paired(lambda: download(url, tmp_path / "dl" / archive.name, sha, progress=False),
                               lambda: _plain_download(url, tmp_path / "plain.tar.gz"), args.repeat)
        server.shutdown()
        server.server_close()
        rows.append(("download over local HTTP + sha256 check", dl_s, plain_s,
                     "urlopen + copyfileobj, no check"))

        print("\n| operation | hint_data | reference | ratio | target | reference is |")
        print("|---|---|---|---|---|---|")
        keys = ["verify", "load_train", "load_test_inputs", "snapshots", "snapshot_file", "download"]
        for key, (name, ours, ref, what) in zip(keys, rows, strict=True):
            ratio = ours / ref if ref > 0 else float("nan")
            verdict = "met" if ratio <= TARGETS[key] else "MISSED"
            print(f"| {name} | {ours * 1e3:.1f} ms | {ref * 1e3:.1f} ms | {ratio:.2f}x | <= {TARGETS[key]}x "
                  f"({verdict}) | {what} |")
        n = max(len(snaps), 1)
        us = [(ours / n * 1e6, ref / n * 1e6) for _, ours, ref, _ in rows[3:5]]
        print(f"\nper snapshot, iter_snapshots end to end: {us[0][0]:.0f} us vs {us[0][1]:.0f} us plain; "
              f"per file once the release is open: {us[1][0]:.0f} us vs {us[1][1]:.0f} us")
        print(f"verify throughput: {total / rows[0][1] / 1e6:.0f} MB/s")
        print(f"pack (deterministic tar.gz): {pack_s:.2f} s, archive {archive.stat().st_size / 1e6:.1f} MB; "
              f"export-public: {export_s:.2f} s")


if __name__ == "__main__":
    main()
