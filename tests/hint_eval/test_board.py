"""The hidden-label board: real ``hint-eval serve`` processes on 127.0.0.1 against SQLite and PostgreSQL.

Covers the contract of docs/design.md section 12 and issue 12: tokens (401), other teams' submissions
(404), the upload limit refused while streaming (413), the daily limit (429), malformed and
foreign files (invalid with the validator's problems, or 4xx; never 500), server-chosen file
names, eight teams at once, SIGKILL mid-scoring and restart, reveal, and that labels, truth
and private scores are never served before reveal. Data: the tiny fake release (the fake_release
fixture, hint_data.synthetic).
"""

from __future__ import annotations

import json
import select
import socket
import threading
import time
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from hint_eval.cli import cli
from tests.board_servers import BoardServer, Postgres, hint_eval, request, upload

pytestmark = pytest.mark.slow


@pytest.fixture
def entries(fake_entries) -> Path:
    """Complete submissions for the fake release (oracle, noisy, noisy-twin, random, invalid, other-version)."""
    return fake_entries


@pytest.fixture(scope="module")
def postgres():
    server = Postgres()
    yield server
    server.stop()


@pytest.fixture(params=["sqlite", "postgresql"])
def db_url(request, tmp_path) -> str:
    if request.param == "sqlite":
        return str(tmp_path / "board.sqlite3")
    return request.getfixturevalue("postgres").new_database()


@pytest.fixture
def sqlite_db(tmp_path) -> str:
    return str(tmp_path / "board.sqlite3")


@pytest.fixture(scope="module")
def shared(fake_release, tmp_path_factory):
    """One SQLite board for the tests that need no special options (each uses its own teams)."""
    root = tmp_path_factory.mktemp("shared-board")
    server = BoardServer(fake_release, str(root / "board.sqlite3"), root / "storage", "--workers", "2").start()
    yield server
    server.stop()


@pytest.fixture
def servers():
    started: list[BoardServer] = []
    yield started
    for server in started:
        server.stop()


def _server(servers, fake_release, db, tmp_path, *options) -> BoardServer:
    server = BoardServer(fake_release, db, tmp_path / "storage", *options)
    servers.append(server)
    return server.start()


def add_team(db: str, name: str) -> str:
    result = CliRunner().invoke(cli, ["team", "add", name, "--db", db])
    assert result.exit_code == 0, result.output
    return result.output.strip().splitlines()[-1]  # the token is the last line


def _file(entries: Path, name: str) -> tuple[str, bytes]:
    path = next((entries / name).glob("predictions.*"))
    return path.name, path.read_bytes()


def _submit(server: BoardServer, token: str, entries: Path, name: str, with_meta: bool = True) -> str:
    fields = {"file": _file(entries, name)}
    if with_meta:
        fields["meta"] = ("meta.json", (entries / name / "meta.json").read_bytes())
    answer = upload(server.url, token, fields)
    assert answer.status == 202, answer.body
    return answer.body["id"]


def _wait_board(server: BoardServer, check, timeout: float = 60) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        board = server.leaderboard()
        if check(board):
            return board
        time.sleep(0.2)
    raise AssertionError(f"the board never got there: {server.leaderboard()}")


# ---- the whole challenge, on both databases ------------------------------------------------------------------------
def test_a_challenge_from_first_submission_to_reveal(db_url, fake_release, entries, tmp_path, servers):
    alpha, beta = add_team(db_url, "alpha"), add_team(db_url, "beta")
    server = _server(servers, fake_release, db_url, tmp_path)

    # the real client: progress bar, prints the id and, with --wait, the public score
    done = hint_eval("submit", str(entries / "oracle" / "predictions.parquet"), "--server", server.url,
                     "--token", alpha, "--wait")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "public half (6 episodes): early recognition " in done.stdout and "accuracy 100.0" in done.stdout
    oracle_id = done.stdout.split("submission ", 1)[1].split()[0]
    refused = hint_eval("submit", str(entries / "noisy" / "predictions.parquet"), "--server", server.url,
                        "--token", "hb_0123456789abcdef_" + "x" * 43)
    assert refused.returncode == 1 and "refused" in refused.stderr and "401" in refused.stderr
    noisy_id = _submit(server, beta, entries, "noisy")
    noisy = server.wait_for(beta, noisy_id)
    assert noisy["status"] == "scored" and set(noisy["scores"]) == {"public"}  # private hidden before reveal
    assert 0 < noisy["scores"]["public"]["accuracy"]["value"] < 1

    # another team's submission is invisible; no token or a wrong one is 401
    assert request(server.url, path=f"/api/submissions/{oracle_id}", token=beta).status == 404
    assert request(server.url, path=f"/api/submissions/{oracle_id}").status == 401
    wrong = request(server.url, path=f"/api/submissions/{oracle_id}", token=alpha[:-4] + "AAAA")
    assert wrong.status == 401 and "not valid" in wrong.body["detail"]

    board = _wait_board(server, lambda b: len(b["entries"]) == 2)
    assert [e["team"] for e in board["entries"]] == ["alpha", "beta"] and board["ranked_on"] == "public"
    served = json.dumps(board) + request(server.url, path="/").body + json.dumps(noisy)
    assert "private" not in json.dumps(board["entries"]) and not board["revealed"]
    for secret in ("label", "truth", "adversarial\"", "snapshot"):  # no labels or per-snapshot data leave the host
        assert secret not in json.dumps(board) and secret not in json.dumps(noisy)
    assert "public half" in served

    reveal = CliRunner().invoke(cli, ["board", "reveal", "--db", db_url])
    assert reveal.exit_code == 0 and "revealed at" in reveal.output
    board = _wait_board(server, lambda b: b["revealed"])
    assert board["ranked_on"] == "private" and all(e["private"]["accuracy"] for e in board["entries"])
    after = request(server.url, path=f"/api/submissions/{noisy_id}", token=beta).body
    assert set(after["scores"]) == {"public", "private"}
    assert "private half" in request(server.url, path="/").body
    again = CliRunner().invoke(cli, ["board", "reveal", "--db", db_url])
    assert again.exit_code == 0 and "already revealed" in again.output


def test_kill_9_mid_scoring_scores_the_submission_again_on_restart(db_url, fake_release, entries, tmp_path,
                                                                   servers):
    token = add_team(db_url, "alpha")
    server = _server(servers, fake_release, db_url, tmp_path, "--hold-s", "30")
    submission = _submit(server, token, entries, "noisy")
    server.wait_for(token, submission, statuses=("scoring",))
    server.kill9()  # the server and its workers, mid-scoring
    server.start("--hold-s", "0")
    scored = server.wait_for(token, submission)
    assert scored["status"] == "scored" and scored["attempts"] == 2
    assert _wait_board(server, lambda b: len(b["entries"]) == 1)["entries"][0]["team"] == "alpha"


# ---- security and bad requests (SQLite) ----------------------------------------------------------------------------
def test_eight_teams_submitting_at_once(shared, entries):
    server = shared
    tokens = {f"team{i}": add_team(server.db, f"team{i}") for i in range(8)}
    answers: dict[str, object] = {}
    barrier = threading.Barrier(8)

    def go(name: str, token: str, entry: str) -> None:
        barrier.wait()
        answers[name] = upload(server.url, token, {"file": _file(entries, entry)})

    names = ["oracle", "noisy", "noisy-twin", "random"]
    threads = [threading.Thread(target=go, args=(n, t, names[i % 4])) for i, (n, t) in enumerate(tokens.items())]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert sorted(a.status for a in answers.values()) == [202] * 8
    ids = {a.body["id"] for a in answers.values()}
    assert len(ids) == 8
    for name, answer in answers.items():
        assert server.wait_for(tokens[name], answer.body["id"])["status"] == "scored"
    board = _wait_board(server, lambda b: set(tokens) <= {e["team"] for e in b["entries"]})
    assert sum(e["team"] in tokens for e in board["entries"]) == 8


def test_limits_daily_and_size_refused_while_streaming(sqlite_db, fake_release, entries, tmp_path, servers):
    token = add_team(sqlite_db, "alpha")
    server = _server(servers, fake_release, sqlite_db, tmp_path, "--daily-limit", "2", "--max-upload-mb", "0.05")
    small = {"file": _file(entries, "oracle")}  # 4 KB parquet
    assert upload(server.url, token, small).status == 202
    assert upload(server.url, token, small).status == 202
    third = upload(server.url, token, small)
    assert third.status == 429 and "allows 2 a day" in third.body["detail"]
    assert int(third.headers["retry-after"]) > 0

    # a Content-Length over the limit is refused before any body byte is read
    token = add_team(sqlite_db, "beta")
    too_big = hint_eval("submit", str(entries / "invalid" / "predictions.csv"), "--server", server.url,
                        "--token", token)  # 221 KB against 0.05 MiB: the client checks first
    assert too_big.returncode == 1 and "over this board's upload limit of 0.05 MiB" in too_big.stderr
    big = request(server.url, "POST", "/api/submissions", token, None,
                  {"Content-Type": "multipart/form-data; boundary=x", "Content-Length": str(10 << 20)})
    assert big.status == 413

    # a chunked upload with no length is cut off once it passes the limit, long before it ends
    host, port = server.url.removeprefix("http://").split(":")
    sock = socket.create_connection((host, int(port)))
    sock.sendall((f"POST /api/submissions HTTP/1.1\r\nHost: {host}\r\nAuthorization: Bearer {token}\r\n"
                  "Content-Type: multipart/form-data; boundary=b\r\nTransfer-Encoding: chunked\r\n\r\n").encode())
    part = b'--b\r\nContent-Disposition: form-data; name="file"; filename="x.csv"\r\n\r\n'
    sent, answer = 0, b""
    chunk = part + b"x" * (64 << 10)
    try:
        while sent < (32 << 20):
            sock.sendall(f"{len(chunk):x}\r\n".encode() + chunk + b"\r\n")
            sent += len(chunk)
            chunk = b"y" * (64 << 10)
            if select.select([sock], [], [], 0.005)[0]:
                answer = sock.recv(65536)
                break
    except OSError:  # the server closed on us; its answer is usually still readable
        try:
            answer = sock.recv(65536)
        except ConnectionResetError:
            answer = b"(reset)"  # Linux may drop the answer when unread upload bytes made the close a reset
    finally:
        sock.close()
    assert answer.startswith(b"HTTP/1.1 413") or answer == b"(reset)", answer[:200]
    assert sent < (16 << 20)  # refused after the limit (50 KiB) plus what the socket buffers hold, not at 32 MiB
    assert not list((tmp_path / "storage" / "tmp").iterdir())  # the partial upload is gone


def test_bad_requests_get_json_4xx_and_bad_files_become_invalid(shared, fake_release, entries, tmp_path):
    server = shared
    token = add_team(server.db, "gamma")
    url = server.url
    not_form = request(url, "POST", "/api/submissions", token, b"{}", {"Content-Type": "application/json"})
    assert not_form.status == 415 and "multipart/form-data" in not_form.body["detail"]
    assert upload(url, token, {"meta": ("meta.json", b"{}")}).status == 422  # no file
    assert upload(url, token, {"file": ("a.csv", b"")}).status == 422  # empty file
    assert upload(url, token, {"file": ("a.csv", b"x"), "other": ("b", b"y")}).status == 400
    assert request(url, path="/api/nothing").status == 404
    assert request(url, path="/api/submissions/..%2F..%2Fetc", token=token).status == 404
    assert request(url, "DELETE", "/api/leaderboard").status == 405

    # a foreign file with a hostile name: stored under a server-chosen name, then marked invalid
    hostile = upload(url, token, {"file": ("../../x.csv", b"\x00\x01 this is not a table")})
    assert hostile.status == 202
    body = server.wait_for(token, hostile.body["id"])
    assert body["status"] == "invalid" and body["problems"]["total"] >= 1
    assert not (tmp_path / "x.csv").exists() and not (tmp_path.parent / "x.csv").exists()
    assert not (server.storage.parent / "x.csv").exists() and not (server.storage.parent.parent / "x.csv").exists()
    stored = [p.name for p in (server.storage / "submissions" / hostile.body["id"]).iterdir()]
    assert stored == ["predictions.csv"]

    # the validator's problems, line and fix included
    bad = upload(url, token, {"file": _file(entries, "invalid")})
    problems = server.wait_for(token, bad.body["id"])["problems"]
    assert problems["items"][0]["line"] == 5 and problems["items"][0]["rule"] == "x-hint.probability_sum"
    assert str(server.storage) not in json.dumps(problems)  # no server paths

    # meta.json that is not JSON, or names another release: invalid, with the reason
    meta = upload(url, token, {"file": _file(entries, "oracle"), "meta": ("meta.json", b"{not json")})
    assert "not JSON" in server.wait_for(token, meta.body["id"])["problems"]["message"]
    other = upload(url, token, {"file": _file(entries, "other-version"),
                                "meta": ("meta.json", (entries / "other-version" / "meta.json").read_bytes())})
    assert "dataset_version" in server.wait_for(token, other.body["id"])["problems"]["message"]

    # trigger frames only: valid for 'hint-eval score', not for a hidden-label board (every frame needed)
    full = pd.read_parquet(entries / "noisy" / "predictions.parquet")
    triggers = pd.read_parquet(fake_release / "test" / "triggers.parquet")[["episode_id", "frame"]]
    partial = full.merge(triggers.drop_duplicates(), on=["episode_id", "frame"])
    short = upload(url, token, {"file": ("p.csv", partial.to_csv(index=False).encode())})
    coverage = server.wait_for(token, short.body["id"])["problems"]
    assert coverage["counts"] == {"public.coverage": len(full) - len(partial)}  # validate_public's rule
    assert "every frame of every test episode" in coverage["items"][0]["fix"]
    assert "Traceback" not in server.log.read_text()  # nothing above reached the 500 handler


def test_tokens_are_hashed_revocable_and_an_idempotent_retry_is_one_submission(shared, entries):
    import sqlite3

    from tests.board_servers import multipart

    server, db = shared, shared.db
    token = add_team(db, "delta")
    stored = sqlite3.connect(db).execute("SELECT token_hash FROM teams WHERE name = 'delta'").fetchone()[0]
    assert token not in stored and len(stored) == 64
    body, kind = multipart({"file": _file(entries, "oracle")})
    headers = {"Content-Type": kind, "Idempotency-Key": "retry-1"}
    first = request(server.url, "POST", "/api/submissions", token, body, headers)
    second = request(server.url, "POST", "/api/submissions", token, body, headers)
    assert first.status == 202 and second.status == 200 and first.body["id"] == second.body["id"]
    listed = request(server.url, path="/api/submissions", token=token).body
    assert [s["id"] for s in listed["submissions"]] == [first.body["id"]] and listed["today"] == 1

    result = CliRunner().invoke(cli, ["team", "list", "--db", db])
    assert result.exit_code == 0 and "delta" in result.output and "active" in result.output
    assert CliRunner().invoke(cli, ["team", "revoke", "delta", "--db", db]).exit_code == 0
    assert request(server.url, path="/api/submissions", token=token).status == 401
    assert "revoked" in CliRunner().invoke(cli, ["team", "list", "--db", db]).output


# ---- the command line ----------------------------------------------------------------------------------------------
def test_team_commands_refuse_bad_input_with_one_paragraph(sqlite_db):
    runner = CliRunner()
    add_team(sqlite_db, "alpha")
    again = runner.invoke(cli, ["team", "add", "alpha", "--db", sqlite_db])
    assert again.exit_code == 1 and "already exists" in again.output
    bad = runner.invoke(cli, ["team", "add", "../x", "--db", sqlite_db])
    assert bad.exit_code == 1 and "must be a team name" in bad.output and "Got '../x'" in bad.output
    unknown = runner.invoke(cli, ["team", "revoke", "nobody", "--db", sqlite_db])
    assert unknown.exit_code == 1 and "teams: alpha" in unknown.output
    url = runner.invoke(cli, ["team", "list", "--db", "nosuchdriver://x"])
    assert url.exit_code == 1 and "Traceback" not in url.output


def test_serve_refuses_a_public_release_and_a_busy_port(sqlite_db, fake_release, tmp_path):
    public = tmp_path / "hint-fake-public"
    import shutil

    shutil.copytree(fake_release, public)
    manifest = json.loads((public / "manifest.json").read_text())
    (public / "manifest.json").write_text(json.dumps({**manifest, "public": True}))
    refused = hint_eval("serve", "--data", str(public), "--db", sqlite_db, "--storage", str(tmp_path / "s"),
                        "--port", "0")
    assert refused.returncode == 1 and "no test labels" in refused.stderr and "Traceback" not in refused.stderr
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        taken = hint_eval("serve", "--data", str(fake_release), "--db", sqlite_db, "--port", str(port))
    assert taken.returncode == 1 and "cannot listen" in taken.stderr


def test_submit_reports_an_unreachable_board(tmp_path, entries):
    from tests.board_servers import free_port

    file = str(entries / "oracle" / "predictions.parquet")
    gone = hint_eval("submit", file, "--server", f"http://127.0.0.1:{free_port()}", "--token", "t", "--retries", "1")
    assert gone.returncode == 1 and "failed after 2 tries" in gone.stderr and "Traceback" not in gone.stderr
    assert "retrying" in gone.stdout


# ---- the page in a browser -----------------------------------------------------------------------------------------
def test_the_served_board_opens_in_headless_chromium(shared, entries, tmp_path):
    from tests.hint_eval.chromium import entry_rows, run_chromium

    token = add_team(shared.db, "epsilon")
    server = shared
    server.wait_for(token, _submit(server, token, entries, "oracle"))
    board = _wait_board(server, lambda b: any(e["team"] == "epsilon" for e in b["entries"]))
    result = run_chromium(tmp_path, "--dump-dom", server.url + "/")
    assert result.returncode == 0, result.stderr[-2000:]
    dom = result.stdout
    assert 'data-state="interactive"' in dom  # the page's own script ran under the served CSP
    assert entry_rows(dom) == [f"{e['team']} / {e['model']}" if e["model"] else e["team"] for e in board["entries"]]
    assert "epsilon / oracle" in entry_rows(dom) and "public half" in dom
    assert "No figures on the hidden-label board" in dom


def _flaky_proxy(target: str) -> tuple[int, threading.Thread]:
    """A loopback proxy to ``target`` for three connections; it drops the second (the upload) mid-request.

    The first is the client's look at /healthz, the third the retried upload.
    """
    host, port = target.removeprefix("http://").split(":")
    listener = socket.create_server(("127.0.0.1", 0))

    def pipe(src: socket.socket, dst: socket.socket) -> None:
        try:
            while data := src.recv(65536):
                dst.sendall(data)
        except OSError:
            pass
        finally:
            dst.close()

    def forward(client: socket.socket) -> None:
        upstream = socket.create_connection((host, int(port)))
        back = threading.Thread(target=pipe, args=(upstream, client))
        back.start()
        pipe(client, upstream)
        back.join(30)

    def run() -> None:
        for i in range(3):
            client, _ = listener.accept()
            if i == 1:
                client.recv(1024)  # part of the upload arrived; the connection drops
                client.close()
            else:
                forward(client)
        listener.close()

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return listener.getsockname()[1], thread


def test_submit_retries_a_dropped_connection(shared, entries):
    from hint_eval.board.client import submit

    token = add_team(shared.db, "zeta")
    port, proxy = _flaky_proxy(shared.url)
    said: list[str] = []
    code = submit(entries / "noisy" / "predictions.parquet", f"http://127.0.0.1:{port}", token, progress=False,
                  retries=2, say=said.append)
    proxy.join(30)
    assert code == 0 and any("retrying" in line for line in said), said
    listed = request(shared.url, path="/api/submissions", token=token).body
    assert len(listed["submissions"]) == 1 and said[-2].startswith(f"submission {listed['submissions'][0]['id']}")
