"""The board's endpoints: module-level handlers on one APIRouter, their state and caller from dependencies.

``POST /api/submissions``, ``GET /api/submissions/{id}``, ``GET /api/submissions``,
``POST /api/submissions/{id}/final`` and ``DELETE`` of it (a team's final choice),
``GET /api/leaderboard``, ``GET /`` and ``GET /healthz`` (docs/design.md section 12). The SQL is in
:mod:`~hint_eval.board.queries`, the upload parser in :mod:`~hint_eval.board.upload`.
"""

from __future__ import annotations

import logging
import uuid
from datetime import UTC, datetime, timedelta
from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, JSONResponse, Response
from starlette.concurrency import run_in_threadpool
from starlette.requests import ClientDisconnect

from hint_eval.board import queries
from hint_eval.board.db import Submission
from hint_eval.board.deps import Board, BoardState, Caller, CallingTeam, Refused, board_state_of, iso
from hint_eval.board.redact import redact
from hint_eval.board.upload import Upload, UploadRejected, read_upload, too_large, upload_ceiling

log = logging.getLogger("hint_eval.board")
router = APIRouter()
# The page inlines its CSS, script and figures; nothing else may load (as its own meta tag says).
PAGE_POLICY = "default-src 'none'; style-src 'unsafe-inline'; script-src 'unsafe-inline'; img-src data:"
ENDPOINTS = ("POST /api/submissions, GET /api/submissions/{id}, POST and DELETE /api/submissions/{id}/final, "
             "GET /api/leaderboard, GET / and GET /healthz")


# ---- the board -----------------------------------------------------------------------------------------------------
@router.get("/api/leaderboard")
async def leaderboard(request: Request) -> Response:
    """The standings as JSON, from memory (rendered by a worker after each scored submission).

    The two cached endpoints read the state off the request instead of through a dependency: FastAPI's
    dependency resolution made a request a third more Python calls (cProfile, 309 against 231).
    """
    cache = board_state_of(request).dispatcher.cache
    return Response(cache.json, media_type="application/json", headers={"Cache-Control": "no-cache"})


@router.get("/")
async def page(request: Request) -> HTMLResponse:
    """The HTML board, from memory, under a policy that lets it load nothing."""
    return HTMLResponse(board_state_of(request).dispatcher.cache.html,
                        headers={"Content-Security-Policy": PAGE_POLICY, "Cache-Control": "no-cache"})


@router.get("/healthz")
def healthz(board: Board) -> JSONResponse:
    """200 with the release, the queue and the limits while the database answers; 503 otherwise."""
    try:
        pending = queries.pending_count(board.factory)
    except Exception as exc:
        log.error("board: health check cannot reach the database", exc_info=exc)
        return JSONResponse({"status": "unavailable", "detail": "the database does not answer"}, status_code=503)
    return JSONResponse({"status": "ok", "dataset_version": board.dispatcher.info.version, "pending": pending,
                         "max_upload_bytes": board.limits.upload_bytes, "daily_limit": board.limits.daily})


# ---- submissions ---------------------------------------------------------------------------------------------------
def over_limit(team: Caller, today: queries.DailyCount, daily: int) -> Refused:
    """The 429 for a team at its daily limit, with Retry-After (seconds to 00:00 UTC)."""
    reset = today.midnight + timedelta(days=1)
    wait = max(int((reset - datetime.now(UTC)).total_seconds()), 1)
    return Refused(429, f"team {team.name!r} has made {today.count} submissions today (UTC); this board allows "
                        f"{daily} a day. Try again after {reset.isoformat(timespec='minutes')} "
                        f"(in {wait // 3600} h {wait % 3600 // 60} min).", {"Retry-After": str(wait)})


def check_before_upload(board: BoardState, team: Caller, key: str | None) -> str | None:
    """The id already stored under ``key``, or None; raise the 429 when the team is at its limit."""
    known, today = queries.known_or_count(board.factory, team.id, key)
    if known is not None:
        return known
    if today.count >= board.limits.daily:
        raise over_limit(team, today, board.limits.daily)
    return None


def store(board: BoardState, team: Caller, upload: Upload, key: str | None) -> tuple[str, bool]:
    """Move the upload into place and add its row; return (id, created)."""
    submission_id = uuid.uuid4().hex
    file_name = upload.file.commit(submission_id)
    try:
        if upload.meta is not None:
            board.storage.write_meta(submission_id, upload.meta)
        row = queries.new_row(submission_id, team.id, key, file_name, upload.file.size)
        known = queries.add_submission(board.factory, board.insert_lock, row, board.limits.daily)
    except queries.OverLimit as exc:
        board.storage.remove(submission_id)
        raise over_limit(team, exc.today, board.limits.daily) from None
    except BaseException:
        board.storage.remove(submission_id)
        raise
    if known is not None:
        board.storage.remove(submission_id)
        return known, False
    return submission_id, True


@router.post("/api/submissions", status_code=202)
async def post_submission(request: Request, board: Board, team: CallingTeam) -> JSONResponse:
    """Admit the upload (one per team at a time, within the quota and the daily limit), stream it to disk, queue it."""
    key = (request.headers.get("idempotency-key") or "").strip()[:64] or None
    most = upload_ceiling(board.limits.upload_bytes)
    length = request.headers.get("content-length", "")
    if length.isdigit() and int(length) > most:
        raise Refused(*too_large(board.limits.upload_bytes))
    refusal = await board.gate.admit(board.factory, team.id, team.name, int(length) if length.isdigit() else most)
    if refusal is not None:
        raise Refused(refusal.status, refusal.message, refusal.headers)
    try:
        known = await run_in_threadpool(check_before_upload, board, team, key)
        if known is not None:
            return JSONResponse({"id": known, "status": "already received"}, status_code=200)
        try:
            upload = await read_upload(dict(request.headers), request.stream(), board.storage,
                                       board.limits.upload_bytes)
        except UploadRejected as exc:
            raise Refused(exc.status, exc.message) from None
        except ClientDisconnect:
            return JSONResponse({"detail": "the client went away before the upload was complete; nothing was "
                                           "stored"}, status_code=400)
        submission_id, created = await run_in_threadpool(store, board, team, upload, key)
    finally:
        board.gate.release(team.id)
    if created:
        board.dispatcher.notify()
        log.info("board: team %s submitted %s (%d bytes)", team.name, submission_id, upload.file.size)
    return JSONResponse({"id": submission_id, "status": "queued" if created else "already received",
                         "url": f"/api/submissions/{submission_id}"}, status_code=202 if created else 200)


def server_paths(board: BoardState) -> dict[str, str]:
    """The host's folders as a team may see them (jobs already name files by their name; older rows may not)."""
    return {str(board.storage.root): "<storage>", str(board.dispatcher.info.root): "the scoring bundle"}


def describe(sub: Submission, team_name: str, revealed: bool, paths: dict[str, str]) -> dict[str, Any]:
    """A submission as its team sees it: status, problems or error, and the scores it may see."""
    out: dict[str, Any] = {
        "id": sub.id, "team": team_name, "status": sub.status, "created_at": iso(sub.created_at),
        "started_at": iso(sub.started_at), "finished_at": iso(sub.finished_at), "size_bytes": sub.size_bytes,
        "model": sub.model, "attempts": sub.attempts, "final": sub.final_at is not None,
    }
    if sub.status == "invalid":
        out["problems"] = redact(sub.problems, paths)
    if sub.status == "failed":
        out["error"] = redact(sub.error, paths)
    if sub.status == "scored":
        out["scores"] = {"public": sub.public_scores}
        if revealed:  # the private half only once the host has revealed it
            out["scores"]["private"] = sub.private_scores
    return out


@router.get("/api/submissions/{submission_id}")
def get_submission(submission_id: str, board: Board, team: CallingTeam) -> dict[str, Any]:
    """One of the caller's submissions (someone else's is as invisible as a missing one)."""
    with board.factory() as session:
        sub = queries.team_submission(session, team.id, submission_id)
        if sub is None:
            raise Refused(404, f"team {team.name!r} has no submission {submission_id!r}: use an id that "
                               "'hint-eval submit' printed for your team (GET /api/submissions lists them)")
        return describe(sub, team.name, queries.is_revealed(session), server_paths(board))


@router.get("/api/submissions")
def list_submissions(board: Board, team: CallingTeam) -> dict[str, Any]:
    """The caller's submissions, newest first, and how many it made today."""
    paths = server_paths(board)
    with board.factory() as session:
        revealed = queries.is_revealed(session)
        rows = queries.team_submissions(session, team.id)
        today = queries.today_count(session, team.id)
        return {"team": team.name, "today": today.count, "daily_limit": board.limits.daily,
                "submissions": [describe(s, team.name, revealed, paths) for s in rows]}


def _final(board: BoardState, team: Caller, submission_id: str, final: bool) -> dict[str, Any]:
    try:
        marked = queries.mark_final(board.factory, board.insert_lock, team.id, team.name, submission_id, final)
    except queries.FinalRefused as exc:
        raise Refused(exc.status, exc.message) from None
    board.dispatcher.rebuild()
    return {"id": submission_id, "final": final, "finals": marked,
            "counts": "after reveal, the best private score of these counts" if marked else
                      "with none marked, the best public submission counts after reveal"}


@router.post("/api/submissions/{submission_id}/final")
def mark_final(submission_id: str, board: Board, team: CallingTeam) -> dict[str, Any]:
    """Mark one of the caller's scored submissions final for the private ranking (at most two)."""
    return _final(board, team, submission_id, True)


@router.delete("/api/submissions/{submission_id}/final")
def unmark_final(submission_id: str, board: Board, team: CallingTeam) -> dict[str, Any]:
    """Take the final mark off one of the caller's submissions."""
    return _final(board, team, submission_id, False)
