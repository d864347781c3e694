"""The board under attack (issue 20; docs/leaderboard.md): real ``hint-eval serve`` processes on 127.0.0.1.

Bounded jobs (memory and time limits, a killed job fails only itself, attempts counted across
restarts), uploads that cannot flood the disk (one per team in flight, the daily limit before the
body, the storage quota, malformed bodies refused with 400 and nothing stored), hygiene (no
server path in an answer, a private database file, nosniff and no server banner, --public for a
non-loopback host), final marks and the baseline rows. Data: the tiny fake release and its shared
entries (tests/hint_eval/conftest.py).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import threading
import time
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from hint_eval.cli import cli
from hint_eval.submission.hostile import csv_gz_bomb, parquet_bomb, wide_csv
from tests.board_servers import BoardServer, hint_eval, multipart, request, upload

pytestmark = pytest.mark.slow
LIMIT_RULES = {"board.memory_limit", "board.time_limit"}


@pytest.fixture
def entries(fake_entries) -> Path:
    return fake_entries


@pytest.fixture(scope="module")
def episode(fake_release) -> str:
    """A real test episode id, so that a hostile file looks like a submission until it is read whole."""
    return str(pd.read_parquet(fake_release / "test" / "labels.parquet")["episode_id"].iloc[0])


@pytest.fixture
def servers():
    started: list[BoardServer] = []
    yield started
    for server in started:
        server.stop()


def _server(servers, fake_release, tmp_path, *options, db: str | None = None) -> BoardServer:
    server = BoardServer(fake_release, db or str(tmp_path / "board.sqlite3"), tmp_path / "storage", *options)
    servers.append(server)
    return server.start()


def add_team(db: str, name: str) -> str:
    result = CliRunner().invoke(cli, ["team", "add", name, "--db", db])
    assert result.exit_code == 0, result.output
    return result.output.strip().splitlines()[-1]


def _file(entries: Path, name: str) -> tuple[str, bytes]:
    path = next((entries / name).glob("predictions.*"))
    return path.name, path.read_bytes()


def _send(server: BoardServer, token: str, path: Path) -> str:
    answer = upload(server.url, token, {"file": (path.name, path.read_bytes())})
    assert answer.status == 202, answer.body
    return answer.body["id"]


def _limit_rule(problems: dict) -> str:
    """The limit a submission's problems name: a job limit of the board, or the validator's own size limit."""
    rules = {item["rule"] for item in problems["items"]}
    named = rules & LIMIT_RULES or {r for r in rules if "limit" in r or "size" in r}
    assert named and "limit" in problems["message"], problems
    return named.pop()


# ---- bounded, isolated jobs ----------------------------------------------------------------------------------------
def test_bombs_end_invalid_naming_the_limit_while_a_good_submission_scores(fake_release, entries, episode, tmp_path,
                                                                          servers):
    db = str(tmp_path / "board.sqlite3")
    tokens = {name: add_team(db, name) for name in ("good", "parquet", "gzip", "wide")}
    server = _server(servers, fake_release, tmp_path, "--workers", "4", "--job-memory-mb", "400",
                     "--job-timeout-s", "20", db=db)
    good = upload(server.url, tokens["good"], {"file": _file(entries, "oracle")}).body["id"]
    bombs = {
        "parquet": _send(server, tokens["parquet"], parquet_bomb(tmp_path / "bomb.parquet", 3_000_000, episode)),
        "gzip": _send(server, tokens["gzip"], csv_gz_bomb(tmp_path / "bomb.csv.gz", 80, episode)),
        "wide": _send(server, tokens["wide"], wide_csv(tmp_path / "wide.csv", 50_000, 10, episode)),
    }
    assert server.wait_for(tokens["good"], good, timeout=120)["status"] == "scored"
    rules = {}
    for name, sid in bombs.items():
        body = server.wait_for(tokens[name], sid, timeout=120)
        assert body["status"] == "invalid", body
        rules[name] = _limit_rule(body["problems"])
        assert str(tmp_path) not in json.dumps(body)  # the file is named by its name only
    if rules["parquet"] in LIMIT_RULES:
        assert rules["parquet"] == rules["gzip"] == "board.memory_limit"
        assert "400 MB" in server.wait_for(tokens["gzip"], bombs["gzip"])["problems"]["message"]
    if rules["wide"] in LIMIT_RULES:
        message = server.wait_for(tokens["wide"], bombs["wide"])["problems"]["message"]
        assert rules["wide"] == "board.time_limit" and "20 s" in message and "--job-timeout-s" in message
    assert "Traceback" not in server.log.read_text()
    assert request(server.url, path="/healthz").status == 200  # the server itself stood

    # the job limits themselves, whatever the validator catches first: a well-formed file under limits too small
    server.stop()
    server.start("--job-memory-mb", "100")  # a job starts at about 150 MB (the imported scorer)
    body = server.wait_for(tokens["good"], upload(server.url, tokens["good"], {"file": _file(entries, "noisy")})
                           .body["id"])
    assert body["status"] == "invalid" and body["problems"]["counts"] == {"board.memory_limit": 1}
    assert "100 MB" in body["problems"]["message"] and "--job-memory-mb" in body["problems"]["message"]
    server.stop()
    server.start("--job-timeout-s", "2", "--hold-s", "5")
    body = server.wait_for(tokens["good"], upload(server.url, tokens["good"], {"file": _file(entries, "random")})
                           .body["id"])
    assert body["status"] == "invalid" and body["problems"]["counts"] == {"board.time_limit": 1}
    assert "2 s" in body["problems"]["message"] and "--job-timeout-s" in body["problems"]["message"]


def test_a_killed_job_fails_only_itself_and_is_never_tried_a_fourth_time(fake_release, entries, tmp_path, servers):
    db = str(tmp_path / "board.sqlite3")
    victim, bystander = add_team(db, "victim"), add_team(db, "bystander")
    server = _server(servers, fake_release, tmp_path, "--workers", "2", "--hold-s", "8", db=db)

    # three crashes in one run: killed, killed, killed -> failed; the other team's job beside it scores
    doomed = upload(server.url, victim, {"file": _file(entries, "noisy")}).body["id"]
    fine = upload(server.url, bystander, {"file": _file(entries, "oracle")}).body["id"]
    for attempt in (1, 2, 3):
        os.kill(server.wait_for_attempt(doomed, attempt), signal.SIGKILL)
    failed = server.wait_for(victim, doomed)
    assert failed["status"] == "failed" and failed["attempts"] == 3 and "3 attempts" in failed["error"]
    scored = server.wait_for(bystander, fine)
    assert scored["status"] == "scored" and scored["attempts"] == 1
    assert request(server.url, path="/api/submissions", token=victim).body["today"] == 0  # failed: not counted

    # across restarts: a crash, then the server killed twice mid-job -> failed at the next start, no fourth try
    again = upload(server.url, victim, {"file": _file(entries, "noisy")}).body["id"]
    os.kill(server.wait_for_attempt(again, 1), signal.SIGKILL)
    server.wait_for_attempt(again, 2)
    server.kill9()
    server.start()
    server.wait_for_attempt(again, 3)
    server.kill9()
    server.start("--hold-s", "0")
    body = server.wait_for(victim, again)
    assert body["status"] == "failed" and body["attempts"] == 3 and "3 times" in body["error"]
    time.sleep(1.5)  # a poll or two of the queue
    assert len(server.job_pids(again)) == 3
    assert request(server.url, path="/api/submissions", token=victim).body["today"] == 0


# ---- uploads ---------------------------------------------------------------------------------------------------------
def _open_upload(url: str, token: str, length: int) -> socket.socket:
    """An upload whose headers and first bytes are sent; the rest is up to the caller."""
    host, port = url.removeprefix("http://").split(":")
    sock = socket.create_connection((host, int(port)))
    sock.sendall((f"POST /api/submissions HTTP/1.1\r\nHost: {host}\r\nAuthorization: Bearer {token}\r\n"
                  f"Content-Type: multipart/form-data; boundary=slow\r\nContent-Length: {length}\r\n\r\n").encode())
    return sock


def test_one_upload_per_team_the_daily_limit_first_and_the_storage_quota(fake_release, entries, tmp_path, servers):
    db = str(tmp_path / "board.sqlite3")
    alpha, beta, gamma = add_team(db, "alpha"), add_team(db, "beta"), add_team(db, "gamma")
    server = _server(servers, fake_release, tmp_path, "--daily-limit", "3", db=db)
    name, data = _file(entries, "oracle")  # 4.4 KB
    body = multipart({"file": (name, data)})[0].replace(b"testboundary7d1f", b"slow")

    # a second upload of a team while its first is in flight: 429 at once; another team is not held up
    slow = _open_upload(server.url, alpha, len(body))
    slow.sendall(body[:100])
    time.sleep(0.3)
    busy = upload(server.url, alpha, {"file": (name, data)})
    assert busy.status == 429 and "already has an upload in progress" in busy.body["detail"]
    assert int(busy.headers["retry-after"]) <= 30  # hint-eval submit waits and tries again
    assert upload(server.url, beta, {"file": (name, data)}).status == 202
    slow.sendall(body[100:])
    assert slow.recv(65536).startswith(b"HTTP/1.1 202")
    slow.close()

    # ten at once from one team: never more stored than the daily limit allows, the rest 429 before their body
    answers: list = []
    barrier = threading.Barrier(10)

    def go() -> None:
        barrier.wait()
        answers.append(upload(server.url, gamma, {"file": (name, data)}))

    threads = [threading.Thread(target=go) for _ in range(10)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    accepted = [a for a in answers if a.status == 202]
    assert 1 <= len(accepted) <= 3 and all(a.status in (202, 429, 507) for a in answers), [a.status for a in answers]
    mine = request(server.url, path="/api/submissions", token=gamma).body
    assert len(mine["submissions"]) == len(accepted)

    # the storage quota: one that leaves less room than one more upload gets 507, and nothing is stored
    stored = sorted(p.name for p in (server.storage / "submissions").iterdir())
    used = sum(f.stat().st_size for f in (server.storage / "submissions").glob("*/predictions.*"))
    server.stop()
    server.start("--storage-quota-mb", f"{(used + len(data) // 2) / 2**20:.6f}")
    full = upload(server.url, add_team(db, "delta"), {"file": (name, data)})
    assert full.status == 507, full.body
    assert "storage is full" in full.body["detail"] and "--storage-quota-mb" in full.body["detail"]
    assert sorted(p.name for p in (server.storage / "submissions").iterdir()) == stored
    assert not list((server.storage / "tmp").iterdir())


MALFORMED = {
    "a 257-character boundary": ("x" * 257, None),
    "a 71-character boundary": ("y" * 71, None),
    "a boundary with a quote-breaking character": ('a"b', None),
    "no closing boundary": ("ok", b'--ok\r\nContent-Disposition: form-data; name="file"; filename="a.csv"\r\n\r\n'
                                  b"x,y\n1,2"),
    "a part header over 4 KB": ("ok", b'--ok\r\nContent-Disposition: form-data; name="file"; x="' + b"a" * 6000
                                + b'"\r\n\r\nx\r\n--ok--\r\n'),
    "no blank line after the part headers": ("ok", b"--ok\r\nContent-Disposition form-data\x00\r\n--ok--\r\n"),
    "bytes that are no form": ("ok", b"\x00\xff" * 500),
    "a meta.json nested 100,000 deep": ("ok", b'--ok\r\nContent-Disposition: form-data; name="meta"\r\n\r\n'
                                        + b"[" * 100_000 + b"]" * 100_000 + b'\r\n--ok\r\nContent-Disposition: '
                                        b'form-data; name="file"; filename="a.csv"\r\n\r\nx\r\n--ok--\r\n'),
    "the field file twice": ("ok", b'--ok\r\nContent-Disposition: form-data; name="file"\r\n\r\nx\r\n--ok\r\n'
                             b'Content-Disposition: form-data; name="file"\r\n\r\ny\r\n--ok--\r\n'),
}


def test_every_malformed_request_gets_a_json_4xx_stores_nothing_and_no_answer_names_a_server_path(
        fake_release, entries, tmp_path, servers):
    db = str(tmp_path / "board.sqlite3")
    token = add_team(db, "alpha")
    server = _server(servers, fake_release, tmp_path, db=db)
    answers = {}
    for what, (boundary, body) in MALFORMED.items():
        answers[what] = request(server.url, "POST", "/api/submissions", token, body or b"--x--\r\n",
                                {"Content-Type": f"multipart/form-data; boundary={boundary}"})
    more = {
        "no boundary": ("POST", "/api/submissions", token, b"x", {"Content-Type": "multipart/form-data"}),
        "JSON instead of a form": ("POST", "/api/submissions", token, b"{}", {"Content-Type": "application/json"}),
        "no token": ("POST", "/api/submissions", None, b"x", {}),
        "a token of another scheme": ("GET", "/api/submissions", None, None, {"Authorization": "Basic eDp5"}),
        "an unknown endpoint": ("GET", "/etc/passwd", None, None, {}),
        "a wrong method": ("PUT", "/api/leaderboard", None, None, {}),
        "an id that is not there": ("GET", "/api/submissions/" + "f" * 500, token, None, {}),
        "a final mark of nothing": ("POST", "/api/submissions/abc/final", token, None, {}),
        "a Content-Length far over the limit": ("POST", "/api/submissions", token, None,
                                                 {"Content-Type": "multipart/form-data; boundary=x",
                                                  "Content-Length": str(10 << 30)}),
    }
    for what, (method, path, who, body, headers) in more.items():
        answers[what] = request(server.url, method, path, who, body, headers)
    for what, answer in answers.items():
        assert 400 <= answer.status < 500, (what, answer.status, answer.body)
        assert isinstance(answer.body, dict) and answer.body["detail"], (what, answer.body)
        assert answer.headers["x-content-type-options"] == "nosniff" and "server" not in answer.headers, what
    for what in MALFORMED:
        assert answers[what].status == 400 and "Nothing was stored" in answers[what].body["detail"], what
    assert "RFC 2046" in answers["a 257-character boundary"].body["detail"]
    assert "truncated" in answers["no closing boundary"].body["detail"]
    assert "deeper than" in answers["a meta.json nested 100,000 deep"].body["detail"]
    assert request(server.url, path="/api/submissions", token=token).body["submissions"] == []
    assert not list((server.storage / "submissions").iterdir()) and not list((server.storage / "tmp").iterdir())

    # what a team does see (an invalid file, its list, the board, the page, health) names no server path
    bad = upload(server.url, token, {"file": _file(entries, "invalid"), "meta": ("meta.json", b"{not json")})
    problems = server.wait_for(token, bad.body["id"])["problems"]
    assert problems["items"] and "predictions.csv" in problems["message"]
    seen = [request(server.url, path=p, token=token) for p in
            (f"/api/submissions/{bad.body['id']}", "/api/submissions", "/api/leaderboard", "/", "/healthz")]
    for answer in seen:
        text = json.dumps(answer.body)
        assert str(server.storage) not in text and str(fake_release) not in text and str(tmp_path) not in text
        assert answer.headers["x-content-type-options"] == "nosniff" and "server" not in answer.headers
    assert "Traceback" not in server.log.read_text()


# ---- hygiene ---------------------------------------------------------------------------------------------------------
def test_the_database_file_and_new_folders_are_private(fake_release, tmp_path, servers):
    db = tmp_path / "new" / "board.sqlite3"
    add_team(str(db), "alpha")
    assert db.stat().st_mode & 0o777 == 0o600 and db.parent.stat().st_mode & 0o777 == 0o700
    old = tmp_path / "old.sqlite3"
    old.touch(mode=0o644)
    old.chmod(0o644)
    server = _server(servers, fake_release, tmp_path, db=str(old))
    for file in (old, old.with_name(old.name + "-wal"), old.with_name(old.name + "-shm")):
        assert not file.exists() or file.stat().st_mode & 0o777 == 0o600, file
    assert old.stat().st_mode & 0o777 == 0o600
    assert server.storage.stat().st_mode & 0o777 == 0o700


def test_a_host_other_machines_can_reach_needs_public(fake_release, tmp_path):
    refused = hint_eval("serve", "--data", str(fake_release), "--db", str(tmp_path / "b.sqlite3"), "--host",
                        "0.0.0.0", "--port", "0")
    assert refused.returncode == 2 and "Traceback" not in refused.stderr
    assert "--public" in refused.stderr and "TLS" in refused.stderr and not (tmp_path / "b.sqlite3").exists()


# ---- what counts: final marks and baselines --------------------------------------------------------------------------
def test_final_marks_choose_the_private_entry(fake_release, entries, tmp_path, servers):
    db = str(tmp_path / "board.sqlite3")
    alpha, beta = add_team(db, "alpha"), add_team(db, "beta")
    server = _server(servers, fake_release, tmp_path, db=db)
    ids = {name: upload(server.url, alpha, {"file": _file(entries, name),
                                            "meta": ("meta.json", (entries / name / "meta.json").read_bytes())})
           .body["id"] for name in ("oracle", "random", "noisy")}
    queued = upload(server.url, beta, {"file": _file(entries, "noisy-twin")}).body["id"]
    for sid in ids.values():
        server.wait_for(alpha, sid)

    cli_mark = hint_eval("submit", "--final", ids["random"], "--server", server.url, "--token", alpha)
    assert cli_mark.returncode == 0 and "marked final" in cli_mark.stdout, cli_mark.stdout + cli_mark.stderr
    second = request(server.url, "POST", f"/api/submissions/{ids['noisy']}/final", alpha)
    assert second.status == 200 and second.body["finals"] == [ids["random"], ids["noisy"]]
    third = request(server.url, "POST", f"/api/submissions/{ids['oracle']}/final", alpha)
    assert third.status == 409 and "at most 2" in third.body["detail"]
    assert request(server.url, "POST", f"/api/submissions/{ids['oracle']}/final", beta).status == 404
    unmark = hint_eval("submit", "--unfinal", ids["noisy"], "--server", server.url, "--token", alpha)
    assert unmark.returncode == 0, unmark.stderr
    listed = {s["id"]: s["final"] for s in request(server.url, path="/api/submissions", token=alpha)
              .body["submissions"]}
    assert listed == {ids["random"]: True, ids["noisy"]: False, ids["oracle"]: False}
    server.wait_for(beta, queued)

    # before reveal: public scores only, each team's best public submission
    board = server.leaderboard()
    alpha_row = next(e for e in board["entries"] if e["team"] == "alpha")
    assert alpha_row["model"] == "oracle" and "private" not in json.dumps(board["entries"])
    assert "private" not in request(server.url, path=f"/api/submissions/{ids['random']}", token=alpha).body["scores"]

    assert CliRunner().invoke(cli, ["board", "reveal", "--db", db]).exit_code == 0
    deadline = time.monotonic() + 60
    while not (board := server.leaderboard())["revealed"] and time.monotonic() < deadline:
        time.sleep(0.2)
    rows = {e["team"]: e for e in board["entries"]}
    assert rows["alpha"]["model"] == "random" and rows["alpha"]["chosen"] == "final mark"
    assert rows["beta"]["chosen"] == "best public"
    late = request(server.url, "POST", f"/api/submissions/{ids['oracle']}/final", alpha)
    assert late.status == 409 and "fixed" in late.body["detail"]


def test_baselines_are_marked_rows_not_ranked_among_teams(fake_release, entries, tmp_path, servers):
    db = str(tmp_path / "board.sqlite3")
    token = add_team(db, "alpha")
    server = _server(servers, fake_release, tmp_path, db=db)
    shipped = tmp_path / "shipped"
    for name in ("oracle", "random"):
        shutil.copytree(entries / name, shipped / name)
    storage = str(server.storage)
    added = CliRunner().invoke(cli, ["board", "add-baselines", str(shipped), "--db", db, "--storage", storage])
    assert added.exit_code == 0 and "queued 2 baseline(s)" in added.output, added.output
    again = CliRunner().invoke(cli, ["board", "add-baselines", str(shipped), "--db", db, "--storage", storage])
    assert again.exit_code == 0 and "already on the board: oracle, random" in again.output
    meta = ("meta.json", (entries / "noisy" / "meta.json").read_bytes())
    server.wait_for(token, upload(server.url, token, {"file": _file(entries, "noisy"), "meta": meta}).body["id"])

    deadline = time.monotonic() + 60
    while len((board := server.leaderboard())["entries"]) < 3 and time.monotonic() < deadline:
        time.sleep(0.2)
    shown = [(e["rank_shown"], e["team"], e["model"], e["baseline"]) for e in board["entries"]]
    assert shown == [("baseline", None, "oracle", True), ("1", "alpha", "noisy", False),
                     ("baseline", None, "random", True)], shown
    assert "baseline: oracle" in request(server.url, path="/").body
    teams = CliRunner().invoke(cli, ["team", "list", "--db", db]).output
    assert "alpha" in teams and "baselines" not in teams
    nowhere = CliRunner().invoke(cli, ["board", "add-baselines", str(tmp_path / "none"), "--db", db])
    assert nowhere.exit_code == 1 and "holds no reference submissions" in nowhere.output
