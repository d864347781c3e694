"""Real servers for the board tests: a PostgreSQL server and ``hint-eval serve``, both on 127.0.0.1.

:class:`Postgres` runs Debian's ``initdb``/``pg_ctl`` (``tests/system_setup.sh`` installs the
``postgresql`` package) in a temporary folder on a free loopback port, as the ``postgres``
user when the tests run as root (PostgreSQL refuses to run as root), and stops it at the end.
:class:`BoardServer` starts ``hint-eval serve --port 0`` in its own process group, reads the
address from its first line, and can stop it, kill it with SIGKILL or start it again.
"""

from __future__ import annotations

import glob
import http.client
import json
import os
import pwd
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

HINT_EVAL = [sys.executable, "-c", "import sys; from hint_eval.cli import main; sys.argv[0] = 'hint-eval'; main()"]


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def hint_eval(*args: str, timeout: float = 120, **kwargs: Any) -> subprocess.CompletedProcess:
    """Run ``hint-eval ARGS`` as a separate process (the real console entry point)."""
    return subprocess.run([*HINT_EVAL, *args], capture_output=True, text=True, timeout=timeout, check=False, **kwargs)


# ---- PostgreSQL ----------------------------------------------------------------------------------------------------
class Postgres:
    """A throwaway PostgreSQL server; :meth:`new_database` gives each test its own database URL."""

    def __init__(self) -> None:
        found = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
        if not found:
            pytest.fail("PostgreSQL is not installed (no /usr/lib/postgresql/*/bin/initdb): run "
                        "'bash tests/system_setup.sh' (apt-get install postgresql) before the test suite; "
                        "'make test' does it.")
        self.bin = Path(found[-1]).parent
        self.root = Path(tempfile.mkdtemp(prefix="hint-board-pg-"))
        self.data = self.root / "data"
        self.port = free_port()
        self.user = None
        if os.geteuid() == 0:
            self.user = "postgres"
            try:
                entry = pwd.getpwnam(self.user)
            except KeyError:
                pytest.fail("running as root, but there is no 'postgres' user to run PostgreSQL as; Debian's "
                            "postgresql package creates it (bash tests/system_setup.sh)")
            os.chown(self.root, entry.pw_uid, entry.pw_gid)
        self._run("initdb", "-D", str(self.data), "-U", "board", "--auth=trust", "-E", "UTF8", "--no-sync")
        self._run("pg_ctl", "-D", str(self.data), "-l", str(self.root / "log"), "-w", "-t", "60", "-o",
                  f"-p {self.port} -h 127.0.0.1 -k {self.root} -c fsync=off", "start")
        self._count = 0

    def _run(self, tool: str, *args: str) -> None:
        cmd = [str(self.bin / tool), *args]
        if self.user:
            cmd = ["runuser", "-u", self.user, "--", *cmd]
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
        if result.returncode:
            log = (self.root / "log").read_text() if (self.root / "log").exists() else ""
            pytest.fail(f"{tool} failed ({result.returncode}): {result.stdout}{result.stderr}{log[-2000:]}")

    def new_database(self) -> str:
        """A fresh empty database; returns its URL."""
        import psycopg

        self._count += 1
        name = f"board{self._count}"
        with psycopg.connect(f"host=127.0.0.1 port={self.port} user=board dbname=postgres", autocommit=True) as conn:
            conn.execute(f"CREATE DATABASE {name}")
        return f"postgresql://board@127.0.0.1:{self.port}/{name}"

    def stop(self) -> None:
        self._run("pg_ctl", "-D", str(self.data), "-m", "fast", "-w", "stop")
        shutil.rmtree(self.root, ignore_errors=True)


# ---- the board server ----------------------------------------------------------------------------------------------
@dataclass
class Answer:
    status: int
    body: Any
    headers: dict[str, str]


def request(url: str, method: str = "GET", path: str = "/", token: str | None = None, body: bytes | None = None,
            headers: dict[str, str] | None = None) -> Answer:
    """One HTTP request to the board; the body is decoded from JSON when it is JSON."""
    host, port = url.removeprefix("http://").split(":")
    conn = http.client.HTTPConnection(host, int(port), timeout=60)
    try:
        sent = dict(headers or {})
        if token is not None:
            sent["Authorization"] = f"Bearer {token}"
        conn.request(method, path, body=body, headers=sent)
        response = conn.getresponse()
        raw = response.read()
        kind = response.getheader("content-type", "")
        data: Any = json.loads(raw) if "json" in kind else raw.decode("utf-8", "replace")
        return Answer(response.status, data, {k.lower(): v for k, v in response.getheaders()})
    finally:
        conn.close()


def multipart(fields: dict[str, tuple[str, bytes]]) -> tuple[bytes, str]:
    """A multipart/form-data body from ``name -> (filename, bytes)``; returns (body, content type)."""
    boundary = "testboundary7d1f"
    out = b""
    for name, (filename, data) in fields.items():
        out += (f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"; filename="{filename}"\r\n'
                "Content-Type: application/octet-stream\r\n\r\n").encode() + data + b"\r\n"
    out += f"--{boundary}--\r\n".encode()
    return out, f"multipart/form-data; boundary={boundary}"


def upload(url: str, token: str | None, fields: dict[str, tuple[str, bytes]]) -> Answer:
    body, kind = multipart(fields)
    return request(url, "POST", "/api/submissions", token, body, {"Content-Type": kind})


class BoardServer:
    """``hint-eval serve`` in its own process group, on a free loopback port."""

    def __init__(self, data: Path, db: str, storage: Path, *options: str) -> None:
        self.data, self.db, self.storage, self.options = data, db, storage, list(options)
        self.process: subprocess.Popen | None = None
        self.url = ""
        self.log = storage.parent / f"{storage.name}-server.log"

    def start(self, *extra: str, timeout: float = 90) -> BoardServer:
        args = ["serve", "--data", str(self.data), "--db", self.db, "--storage", str(self.storage), "--port", "0",
                "--host", "127.0.0.1", "--workers", "1", "--bootstrap", "50", *self.options, *extra]
        with open(self.log, "ab") as log:
            self.process = subprocess.Popen([*HINT_EVAL, *args], stdout=subprocess.PIPE, stderr=log,
                                            start_new_session=True)
        assert self.process.stdout is not None
        deadline = time.monotonic() + timeout
        line = self.process.stdout.readline().decode()
        if "http://" not in line:
            self.process.wait(timeout=30)
            pytest.fail(f"hint-eval serve did not start: {line}\n{self.log.read_text()[-3000:]}")
        self.url = line.split("http://", 1)[1].split()[0].rstrip(",")
        self.url = f"http://{self.url}"
        while time.monotonic() < deadline:
            try:
                if request(self.url, path="/healthz").status == 200:
                    return self
            except OSError:
                pass
            time.sleep(0.2)
        pytest.fail(f"hint-eval serve never answered /healthz\n{self.log.read_text()[-3000:]}")

    def stop(self) -> None:
        if self.process and self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGTERM)
            try:
                self.process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait(timeout=30)

    def kill9(self) -> None:
        """SIGKILL the server and its worker processes at once, as a crash or power cut would."""
        assert self.process is not None
        os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait(timeout=30)

    def wait_for(self, token: str, submission_id: str, statuses: tuple[str, ...] = ("scored", "invalid", "failed"),
                 timeout: float = 90) -> dict:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            answer = request(self.url, path=f"/api/submissions/{submission_id}", token=token)
            assert answer.status == 200, answer.body
            if answer.body["status"] in statuses:
                return answer.body
            time.sleep(0.2)
        raise AssertionError(f"{submission_id} never reached {statuses}; log:\n{self.log.read_text()[-3000:]}")

    def leaderboard(self) -> dict:
        answer = request(self.url, path="/api/leaderboard")
        assert answer.status == 200
        return answer.body

    def job_pids(self, submission_id: str) -> list[int]:
        """The process of each attempt at ``submission_id`` so far, from the log (of every start of this server)."""
        found = re.findall(rf"scoring {submission_id} \(attempt \d+ of \d+\) in process (\d+)", self.log.read_text())
        return [int(pid) for pid in found]

    def wait_for_attempt(self, submission_id: str, attempt: int, timeout: float = 60) -> int:
        """Wait until attempt ``attempt`` at ``submission_id`` has started; return its process id."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            pids = self.job_pids(submission_id)
            if len(pids) >= attempt:
                return pids[attempt - 1]
            time.sleep(0.05)
        raise AssertionError(f"attempt {attempt} at {submission_id} never started; log:\n"
                             f"{self.log.read_text()[-3000:]}")
