"""The hidden-label board under load, on loopback only, every loop bounded in count and time.

Measures, in one run on this machine, against a real ``hint-eval serve`` process (SQLite, 2 workers):
1. full-size submissions (300 episodes x 600 frames x 3 noise levels = 540,000 rows) scored per
   minute: SUBMISSIONS uploads from different teams at once, from the first upload to the last
   score; reference: the same submission scored in this process with ``hint_eval.score`` on
   the full test set (the board scores two halves and renders the board besides);
2. p95 latency of ``GET /api/leaderboard`` with 50 concurrent clients (keep-alive connections,
   REQUESTS each), against ``GET /healthz`` (one database query) with the same clients;
3. the server's memory (RSS of the API process, and of its worker processes) while a 200 MB
   upload streams in, against its RSS just before.

The test set is synthesized at release size (only what scoring reads: labels, per-frame ids,
triggers, manifest) under a temporary folder; it is not a generated world. Prints a Markdown
block for docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import hashlib
import http.client
import json
import os
import platform
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

EPISODES, FRAMES, NOISE = 300, 600, (0.0, 0.05, 0.1)
CLIENTS, REQUESTS = 50, 40
UPLOAD_MB = 200
HINT_EVAL = [sys.executable, "-c", "import sys; from hint_eval.cli import main; sys.argv[0] = 'hint-eval'; main()"]


# ---- a release-sized test set ----------------------------------------------------------------------------------------
def build_bundle(root: Path, seed: int = 0) -> Path:
    """Write a release folder with 300 test episodes of 600 frames: labels, per-frame ids, triggers, manifest."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    import schemas

    layout = schemas.layout()
    rng = np.random.default_rng(seed)
    out = root / "hint-2.0"
    ids = sorted(hashlib.sha256(f"bench-{i}".encode()).hexdigest()[:12] for i in range(EPISODES))
    labels = np.tile([0, 1, 2], EPISODES // 3)
    rng.shuffle(labels)

    def write(df: pd.DataFrame, rel: str) -> None:
        path = out / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.Table.from_pandas(df, preserve_index=False), path)

    write(pd.DataFrame({"episode_id": ids, "label": labels.astype(np.int8)}), "test/labels.parquet")
    frame = np.tile(np.arange(FRAMES, dtype=np.int32), EPISODES)
    write(pd.DataFrame({"episode_id": np.repeat(ids, FRAMES), "frame": frame, "t": frame / 10.0}),
          "test/truth.parquet")
    rows = []
    for eid, label in zip(ids, labels, strict=True):
        for r in layout["triggers"]["spatial"]:
            if label != 0 or r > 1:  # adversaries keep 1 m, so the 1 m cell lacks them (as in a real release)
                f = int(rng.integers(80, 400))
                rows.append((f"{eid}-s{r}", eid, "spatial", r, f, f / 10.0, label))
        for tau in layout["triggers"]["temporal"]:
            rows.append((f"{eid}-t{tau}", eid, "temporal", tau, 10 * tau, float(tau), label))
    trig = pd.DataFrame(rows, columns=["snapshot_id", "episode_id", "trigger_type", "trigger_value", "frame", "t",
                                       "label"]).astype({"trigger_value": np.int32, "frame": np.int32,
                                                         "label": np.int8})
    write(trig, "test/triggers.parquet")
    for s in NOISE:  # scoring only checks that each noise level is offered
        write(pd.DataFrame({"episode_id": ids[:1], "frame": [0]}), f"test/noise-{s:.2f}/lidar.parquet")
    manifest = {"format_version": layout["format_version"], "version": "2.0", "generator_version": "bench",
                "config_digest": "0" * 64, "public": False, "files": []}
    (out / "manifest.json").write_text(json.dumps(manifest))
    return out


def write_submission(bundle: Path, accuracy: float, seed: int, path: Path) -> Path:
    """A full-size submission whose per-frame predictions are right with probability ``accuracy``."""
    rng = np.random.default_rng(seed)
    labels = pd.read_parquet(bundle / "test/labels.parquet")
    true = np.repeat(labels["label"].to_numpy(np.int64), FRAMES)
    parts = []
    for k, s in enumerate(NOISE):
        ok = rng.random(true.size) < accuracy - 0.05 * k
        pred = np.where(ok, true, (true + rng.integers(1, 3, true.size)) % 3)
        proba = np.full((true.size, 3), 0.1)
        proba[np.arange(true.size), pred] = 0.8
        parts.append(pd.DataFrame({"episode_id": np.repeat(labels["episode_id"].to_numpy(), FRAMES),
                                   "frame": np.tile(np.arange(FRAMES), EPISODES), "noise": s,
                                   "p_adversarial": proba[:, 0], "p_collaborative": proba[:, 1],
                                   "p_neutral": proba[:, 2]}))
    pd.concat(parts, ignore_index=True).to_parquet(path, index=False)
    return path


# ---- the server ----------------------------------------------------------------------------------------------------
class Server:
    def __init__(self, bundle: Path, root: Path, *options: str) -> None:
        self.log = open(root / "server.log", "ab")  # noqa: SIM115 (closed in stop)
        args = ["serve", "--data", str(bundle), "--db", str(root / "board.sqlite3"), "--storage", str(root / "st"),
                "--port", "0", "--workers", "2", "--daily-limit", "1000", *options]
        self.process = subprocess.Popen([*HINT_EVAL, *args], stdout=subprocess.PIPE, stderr=self.log,
                                        start_new_session=True)
        line = self.process.stdout.readline().decode()  # type: ignore[union-attr]
        match = re.search(r"http://([\d.]+):(\d+)", line)
        if not match:
            raise SystemExit(f"hint-eval serve did not start: {line}")
        self.host, self.port = match.group(1), int(match.group(2))
        self.db = str(root / "board.sqlite3")

    def request(self, method: str, path: str, token: str | None = None, body=None, headers=None):
        conn = http.client.HTTPConnection(self.host, self.port, timeout=600)
        try:
            sent = dict(headers or {})
            if token:
                sent["Authorization"] = f"Bearer {token}"
            conn.request(method, path, body=body, headers=sent)
            response = conn.getresponse()
            return response.status, response.read()
        finally:
            conn.close()

    def children(self) -> list[int]:
        out = subprocess.run(["pgrep", "-P", str(self.process.pid)], capture_output=True, text=True, check=False)
        return [int(p) for p in out.stdout.split()]

    def stop(self) -> None:
        os.killpg(self.process.pid, signal.SIGTERM)
        self.process.wait(timeout=60)
        self.log.close()


def rss_mb(pid: int) -> float:
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return 0.0
    return int(re.search(r"VmRSS:\s+(\d+)", text).group(1)) / 1024  # type: ignore[union-attr]


def add_team(db: str, name: str) -> str:
    out = subprocess.run([*HINT_EVAL, "team", "add", name, "--db", db], capture_output=True, text=True, check=True)
    return out.stdout.strip().splitlines()[-1]


def upload_body(path: Path) -> tuple[bytes, str]:
    boundary = "benchboundary"
    head = (f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="p.parquet"\r\n\r\n').encode()
    return head + path.read_bytes() + f"\r\n--{boundary}--\r\n".encode(), f"multipart/form-data; boundary={boundary}"


# ---- the three measurements ----------------------------------------------------------------------------------------
def bench_throughput(server: Server, bundle: Path, files: list[Path], timeout_s: float) -> dict:
    from hint_eval import score

    t0 = time.perf_counter()
    score(files[0], data=bundle, bootstrap=1000, seed=0)
    single = time.perf_counter() - t0
    tokens = [add_team(server.db, f"team{i:02d}") for i in range(len(files))]
    ids: list[str] = []
    start = time.perf_counter()
    for token, path in zip(tokens, files, strict=True):
        body, kind = upload_body(path)
        status, raw = server.request("POST", "/api/submissions", token, body, {"Content-Type": kind})
        assert status == 202, raw
        ids.append(json.loads(raw)["id"])
    pending = dict(zip(ids, tokens, strict=True))
    finished: dict[str, str] = {}
    while pending and time.perf_counter() - start < timeout_s:
        for sid, token in list(pending.items()):
            status, raw = server.request("GET", f"/api/submissions/{sid}", token)
            state = json.loads(raw)["status"]
            if state in ("scored", "invalid", "failed"):
                finished[sid] = state
                del pending[sid]
        time.sleep(0.5)
    elapsed = time.perf_counter() - start
    return {"submissions": len(files), "scored": sum(s == "scored" for s in finished.values()),
            "unfinished": len(pending), "seconds": elapsed,
            "per_minute": 60 * len(finished) / elapsed, "single_s": single,
            "reference_per_minute_2_cores": 2 * 60 / single}


def _latencies(server: Server, path: str) -> np.ndarray:
    times: list[float] = []
    lock = threading.Lock()
    barrier = threading.Barrier(CLIENTS)

    def client() -> None:
        conn = http.client.HTTPConnection(server.host, server.port, timeout=60)
        mine = []
        barrier.wait()
        for _ in range(REQUESTS):
            t = time.perf_counter()
            conn.request("GET", path)
            response = conn.getresponse()
            response.read()
            mine.append(time.perf_counter() - t)
        conn.close()
        with lock:
            times.extend(mine)

    threads = [threading.Thread(target=client) for _ in range(CLIENTS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    return np.asarray(times) * 1000


def bench_latency(server: Server) -> dict:
    board = _latencies(server, "/api/leaderboard")
    health = _latencies(server, "/healthz")
    _, raw = server.request("GET", "/api/leaderboard")
    return {"p50": float(np.percentile(board, 50)), "p95": float(np.percentile(board, 95)), "n": board.size,
            "health_p50": float(np.percentile(health, 50)), "health_p95": float(np.percentile(health, 95)),
            "bytes": len(raw), "entries": len(json.loads(raw)["entries"])}


def bench_memory(server: Server, token: str) -> dict:
    boundary = "membench"
    head = f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="big.csv"\r\n\r\n'.encode()
    tail = f"\r\n--{boundary}--\r\n".encode()
    size = UPLOAD_MB << 20
    before = rss_mb(server.process.pid)
    workers_before = sum(rss_mb(p) for p in server.children())
    peak, stop = [before], threading.Event()

    def sample() -> None:
        while not stop.is_set():
            peak.append(rss_mb(server.process.pid))
            time.sleep(0.02)

    sampler = threading.Thread(target=sample)
    sampler.start()
    conn = http.client.HTTPConnection(server.host, server.port, timeout=600)
    conn.putrequest("POST", "/api/submissions")
    for k, v in {"Authorization": f"Bearer {token}", "Content-Type": f"multipart/form-data; boundary={boundary}",
                 "Content-Length": str(len(head) + size + len(tail))}.items():
        conn.putheader(k, v)
    conn.endheaders()
    t0 = time.perf_counter()
    conn.send(head)
    chunk = (b"episode_id,frame,noise,p_adversarial,p_collaborative,p_neutral\n" * 17000)[: 1 << 20]
    assert len(chunk) == 1 << 20  # the Content-Length above counts whole MiB
    for _ in range(UPLOAD_MB):
        conn.send(chunk)
    conn.send(tail)
    response = conn.getresponse()
    response.read()
    seconds = time.perf_counter() - t0
    conn.close()
    stop.set()
    sampler.join()
    return {"status": response.status, "before": before, "peak": max(peak), "seconds": seconds,
            "workers": workers_before}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--submissions", type=int, default=10, help="full-size submissions for the throughput run")
    parser.add_argument("--timeout", type=float, default=900, help="give up waiting for scores after this long")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-board-") as tmp:
        root = Path(tmp)
        t0 = time.perf_counter()
        bundle = build_bundle(root)
        files = [write_submission(bundle, 0.5 + 0.04 * i, i, root / f"sub{i}.parquet")
                 for i in range(args.submissions)]
        setup = time.perf_counter() - t0
        server = Server(bundle, root, "--max-upload-mb", str(UPLOAD_MB + 16))
        try:
            rate = bench_throughput(server, bundle, files, args.timeout)
            latency = bench_latency(server)
            memory = bench_memory(server, add_team(server.db, "memory"))
        finally:
            server.stop()
    print(f"## Hidden-label board (`bench/bench_board.py`)\n\n{platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, Python {platform.python_version()}; shared machine (other engineers' jobs ran "
          f"at the same time, load average {os.getloadavg()[0]:.1f} at the end). Synthetic release-sized test set "
          f"({EPISODES} episodes x {FRAMES} frames, {len(NOISE)} noise levels) built in {setup:.0f} s.\n")
    print("| measurement | result | target / reference |\n|---|---|---|")
    print(f"| full-size submissions (540,000 rows) scored per minute, 2 workers | **{rate['per_minute']:.1f}** "
          f"({rate['scored']} of {rate['submissions']} scored in {rate['seconds']:.0f} s, {rate['unfinished']} "
          f"unfinished) | >= 10; one `hint_eval.score` in-process: {rate['single_s']:.1f} s, i.e. "
          f"{rate['reference_per_minute_2_cores']:.1f}/min on 2 cores if perfectly parallel |")
    print(f"| `GET /api/leaderboard`, {CLIENTS} concurrent clients x {REQUESTS} | p95 **{latency['p95']:.1f} ms** "
          f"(p50 {latency['p50']:.1f} ms; {latency['entries']} entries, {latency['bytes']:,} bytes) | < 50 ms; "
          f"`GET /healthz` (one query), same clients: p95 {latency['health_p95']:.1f} ms, p50 "
          f"{latency['health_p50']:.1f} ms |")
    print(f"| API process RSS while a {UPLOAD_MB} MB upload streams in | peak **{memory['peak']:.0f} MB** (before: "
          f"{memory['before']:.0f} MB; upload took {memory['seconds']:.1f} s, answered {memory['status']}) | < 300 MB; "
          f"the two worker processes held {memory['workers']:.0f} MB together |")


if __name__ == "__main__":
    main()
