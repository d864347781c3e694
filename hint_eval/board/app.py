"""The board's HTTP API (FastAPI): submissions, standings, the HTML page and a health check.

Every refusal is a JSON ``{"detail": "..."}`` with a 4xx status that names what was wrong and
the fix; an unexpected failure is logged with its traceback and answered with a JSON 500
that shows none of it. Authentication is ``Authorization: Bearer TOKEN``.
"""

import logging
import threading
import uuid
from contextlib import asynccontextmanager
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Annotated, Any

from fastapi import Depends, FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, Response
from sqlalchemy import func, select, text
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.requests import ClientDisconnect

from hint_eval.board.auth import team_for_token
from hint_eval.board.db import BoardRow, Submission, Team, now, transaction
from hint_eval.board.storage import Storage
from hint_eval.board.upload import Upload, UploadRejected, read_upload
from hint_eval.board.worker import Dispatcher

log = logging.getLogger("hint_eval.board")
# The page inlines its CSS, script and figures; nothing else may load (as its own meta tag says).
PAGE_POLICY = "default-src 'none'; style-src 'unsafe-inline'; script-src 'unsafe-inline'; img-src data:"


class Refused(Exception):
    """A request answered with ``status`` and a JSON message."""

    def __init__(self, status: int, message: str, headers: dict[str, str] | None = None) -> None:
        super().__init__(message)
        self.status, self.message, self.headers = status, message, headers or {}


@dataclass(frozen=True)
class Limits:
    """Per-team daily submissions and the upload size."""

    daily: int
    upload_bytes: int


@dataclass(frozen=True)
class Caller:
    """The authenticated team."""

    id: int
    name: str


def as_utc(value: datetime | None) -> datetime | None:
    """A stored time as aware UTC (SQLite hands back naive datetimes)."""
    if value is None:
        return None
    return value if value.tzinfo else value.replace(tzinfo=UTC)


def iso(value: datetime | None) -> str | None:
    return None if value is None else as_utc(value).isoformat(timespec="seconds")  # type: ignore[union-attr]


def create_app(factory: sessionmaker[Session], storage: Storage, dispatcher: Dispatcher, limits: Limits) -> FastAPI:
    """The FastAPI app; the dispatcher starts and stops with it."""

    @asynccontextmanager
    async def lifespan(_app: FastAPI):
        await run_in_threadpool(dispatcher.start)
        yield
        await run_in_threadpool(dispatcher.stop)

    app = FastAPI(title="HINT-Bench hidden-label board", lifespan=lifespan, docs_url=None, redoc_url=None,
                  openapi_url=None)
    insert_lock = threading.Lock()

    # ---- errors ----------------------------------------------------------------------------------------------------
    @app.exception_handler(Refused)
    async def refused(_request: Request, exc: Refused) -> JSONResponse:
        return JSONResponse({"detail": exc.message}, status_code=exc.status, headers=exc.headers)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(_request: Request, exc: StarletteHTTPException) -> JSONResponse:
        detail = exc.detail if exc.status_code != 404 else (
            "no such endpoint: the board serves POST /api/submissions, GET /api/submissions/{id}, "
            "GET /api/leaderboard, GET / and GET /healthz")
        return JSONResponse({"detail": detail}, status_code=exc.status_code, headers=getattr(exc, "headers", None))

    @app.exception_handler(RequestValidationError)
    async def bad_request(_request: Request, exc: RequestValidationError) -> JSONResponse:
        return JSONResponse({"detail": f"malformed request: {exc.errors()}"}, status_code=422)

    @app.exception_handler(Exception)
    async def unexpected(request: Request, exc: Exception) -> JSONResponse:
        log.error("board: %s %s failed", request.method, request.url.path, exc_info=exc)
        return JSONResponse({"detail": "internal error; the host's log has the details"}, status_code=500)

    # ---- authentication --------------------------------------------------------------------------------------------
    def caller(request: Request) -> Caller:
        header = request.headers.get("authorization", "")
        scheme, _, token = header.partition(" ")
        challenge = {"WWW-Authenticate": "Bearer"}
        if scheme.lower() != "bearer" or not token.strip():
            raise Refused(401, "no token: send 'Authorization: Bearer <token>' with the token that "
                               "'hint-eval team add' printed for your team", challenge)
        with factory() as session:
            team = team_for_token(session, token.strip())
            if team is None:
                raise Refused(401, "the token is not valid (unknown, mistyped or revoked): use the token the host "
                                   "gave your team, or ask the host for a new one", challenge)
            return Caller(team.id, team.name)

    # ---- submissions -----------------------------------------------------------------------------------------------
    def today_count(session: Session, team_id: int) -> tuple[int, datetime]:
        midnight = datetime.now(UTC).replace(hour=0, minute=0, second=0, microsecond=0)
        count = session.scalar(select(func.count()).select_from(Submission)
                               .where(Submission.team_id == team_id, Submission.created_at >= midnight)) or 0
        return int(count), midnight

    def over_limit(team: Caller, count: int, midnight: datetime) -> Refused:
        reset = midnight + timedelta(days=1)
        wait = max(int((reset - datetime.now(UTC)).total_seconds()), 1)
        return Refused(429, f"team {team.name!r} has made {count} submissions today (UTC); this board allows "
                            f"{limits.daily} a day. Try again after {reset.isoformat(timespec='minutes')} "
                            f"(in {wait // 3600} h {wait % 3600 // 60} min).", {"Retry-After": str(wait)})

    def existing(session: Session, team: Caller, key: str | None) -> Submission | None:
        if not key:
            return None
        return session.scalar(select(Submission).where(Submission.team_id == team.id, Submission.client_key == key))

    def check_before_upload(team: Caller, key: str | None) -> str | None:
        with factory() as session:
            if (found := existing(session, team, key)) is not None:
                return found.id
            count, midnight = today_count(session, team.id)
        if count >= limits.daily:
            raise over_limit(team, count, midnight)
        return None

    def insert(team: Caller, upload: Upload, key: str | None) -> tuple[str, bool]:
        """Move the upload into place and add its row; return (id, created)."""
        submission_id = uuid.uuid4().hex
        file_name = upload.file.commit(submission_id)
        try:
            if upload.meta is not None:
                storage.write_meta(submission_id, upload.meta)
            with insert_lock, transaction(factory) as session:
                session.scalar(select(Team.id).where(Team.id == team.id).with_for_update())  # serializes per team
                if (found := existing(session, team, key)) is not None:
                    raise _Duplicate(found.id)
                count, midnight = today_count(session, team.id)
                if count >= limits.daily:
                    raise over_limit(team, count, midnight)
                session.add(Submission(id=submission_id, team_id=team.id, client_key=key, file_name=file_name,
                                       size_bytes=upload.file.size, status="queued", created_at=now()))
        except _Duplicate as dup:
            storage.remove(submission_id)
            return dup.id, False
        except IntegrityError:  # the same Idempotency-Key raced in from a retry
            storage.remove(submission_id)
            with factory() as session:
                found = existing(session, team, key)
            if found is None:
                raise
            return found.id, False
        except BaseException:
            storage.remove(submission_id)
            raise
        return submission_id, True

    @app.post("/api/submissions", status_code=202)
    async def post_submission(request: Request, team: Annotated[Caller, Depends(caller)]) -> JSONResponse:
        key = (request.headers.get("idempotency-key") or "").strip()[:64] or None
        known = await run_in_threadpool(check_before_upload, team, key)
        if known is not None:
            return JSONResponse({"id": known, "status": "already received"}, status_code=200)
        try:
            upload = await read_upload(dict(request.headers), request.stream(), storage, limits.upload_bytes)
        except UploadRejected as exc:
            raise Refused(exc.status, exc.message) from None
        except ClientDisconnect:
            return JSONResponse({"detail": "the client went away before the upload was complete"}, status_code=400)
        submission_id, created = await run_in_threadpool(insert, team, upload, key)
        if created:
            dispatcher.notify()
            log.info("board: team %s submitted %s (%d bytes)", team.name, submission_id, upload.file.size)
        return JSONResponse({"id": submission_id, "status": "queued" if created else "already received",
                             "url": f"/api/submissions/{submission_id}"}, status_code=202 if created else 200)

    def describe(sub: Submission, team_name: str, revealed: bool) -> dict[str, Any]:
        out: dict[str, Any] = {
            "id": sub.id, "team": team_name, "status": sub.status, "created_at": iso(sub.created_at),
            "started_at": iso(sub.started_at), "finished_at": iso(sub.finished_at), "size_bytes": sub.size_bytes,
            "model": sub.model, "attempts": sub.attempts,
        }
        if sub.status == "invalid":
            out["problems"] = sub.problems
        if sub.status == "failed":
            out["error"] = sub.error
        if sub.status == "scored":
            out["scores"] = {"public": sub.public_scores}
            if revealed:  # the private half only once the host has revealed it
                out["scores"]["private"] = sub.private_scores
        return out

    def fetch(team: Caller, submission_id: str) -> dict[str, Any]:
        with factory() as session:
            sub = session.get(Submission, submission_id[:32])
            if sub is None or sub.team_id != team.id:  # someone else's is as invisible as a missing one
                raise Refused(404, f"team {team.name!r} has no submission {submission_id!r}: use an id that "
                                   "'hint-eval submit' printed for your team (GET /api/submissions lists them)")
            revealed = session.scalar(select(BoardRow.revealed_at).where(BoardRow.id == 1)) is not None
            return describe(sub, team.name, revealed)

    def own(team: Caller) -> dict[str, Any]:
        with factory() as session:
            revealed = session.scalar(select(BoardRow.revealed_at).where(BoardRow.id == 1)) is not None
            rows = session.scalars(select(Submission).where(Submission.team_id == team.id)
                                   .order_by(Submission.created_at.desc())).all()
            count, _ = today_count(session, team.id)
            return {"team": team.name, "today": count, "daily_limit": limits.daily,
                    "submissions": [describe(s, team.name, revealed) for s in rows]}

    @app.get("/api/submissions/{submission_id}")
    def get_submission(submission_id: str, team: Annotated[Caller, Depends(caller)]) -> dict[str, Any]:
        return fetch(team, submission_id)

    @app.get("/api/submissions")
    def list_submissions(team: Annotated[Caller, Depends(caller)]) -> dict[str, Any]:
        return own(team)

    # ---- the board -------------------------------------------------------------------------------------------------
    @app.get("/api/leaderboard")
    async def leaderboard() -> Response:
        return Response(dispatcher.cache.json, media_type="application/json", headers={"Cache-Control": "no-cache"})

    @app.get("/")
    async def page() -> HTMLResponse:
        return HTMLResponse(dispatcher.cache.html, headers={"Content-Security-Policy": PAGE_POLICY,
                                                            "X-Content-Type-Options": "nosniff",
                                                            "Cache-Control": "no-cache"})

    @app.get("/healthz")
    def healthz() -> JSONResponse:
        try:
            with factory() as session:
                session.execute(text("SELECT 1"))
                queued = session.scalar(select(func.count()).select_from(Submission)
                                        .where(Submission.status.in_(("queued", "scoring"))))
        except Exception as exc:
            log.error("board: health check cannot reach the database", exc_info=exc)
            return JSONResponse({"status": "unavailable", "detail": "the database does not answer"},
                                status_code=503)
        return JSONResponse({"status": "ok", "dataset_version": dispatcher.info.version, "pending": queued,
                             "max_upload_bytes": limits.upload_bytes, "daily_limit": limits.daily})

    return app


class _Duplicate(Exception):
    """A retried upload whose Idempotency-Key is already stored."""

    def __init__(self, submission_id: str) -> None:
        super().__init__(submission_id)
        self.id = submission_id
