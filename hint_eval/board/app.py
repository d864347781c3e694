"""The board's HTTP API (FastAPI): the app, its error answers and its life cycle.

The endpoints are in :mod:`~hint_eval.board.routes` and get what they need through the
dependencies of :mod:`~hint_eval.board.deps`. Every refusal is a JSON ``{"detail": "..."}``
with a 4xx status that names what was wrong and the fix; an unexpected failure is logged with
its traceback and answered with a JSON 500 that shows none of it. Authentication is
``Authorization: Bearer TOKEN``.
"""

from __future__ import annotations

import logging
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.orm import Session, sessionmaker
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from hint_eval.board.admission import UploadGate
from hint_eval.board.deps import BoardState, Limits, Refused
from hint_eval.board.routes import ENDPOINTS, router
from hint_eval.board.storage import Storage
from hint_eval.board.worker import Dispatcher

log = logging.getLogger("hint_eval.board")


@asynccontextmanager
async def lifespan(app: FastAPI):
    """Start the dispatcher with the app and stop it after."""
    dispatcher = app.state.board.dispatcher
    await run_in_threadpool(dispatcher.start)
    yield
    await run_in_threadpool(dispatcher.stop)


async def refused(_request: Request, exc: Refused) -> JSONResponse:
    return JSONResponse({"detail": exc.message}, status_code=exc.status, headers=exc.headers)


async def http_error(_request: Request, exc: StarletteHTTPException) -> JSONResponse:
    detail = exc.detail if exc.status_code != 404 else f"no such endpoint: the board serves {ENDPOINTS}"
    return JSONResponse({"detail": detail}, status_code=exc.status_code, headers=getattr(exc, "headers", None))


async def bad_request(_request: Request, exc: RequestValidationError) -> JSONResponse:
    return JSONResponse({"detail": f"malformed request: {exc.errors()}"}, status_code=422)


async def unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.error("board: %s %s failed", request.method, request.url.path, exc_info=exc)
    return JSONResponse({"detail": "internal error; the host's log has the details"}, status_code=500)


class BoardApp(FastAPI):
    """The FastAPI app, with :class:`SecurityHeaders` outside all of its middleware (the 500 answer included)."""

    def build_middleware_stack(self) -> ASGIApp:
        return SecurityHeaders(super().build_middleware_stack())


class SecurityHeaders:
    """ASGI wrapper: every answer carries ``X-Content-Type-Options: nosniff`` (browsers take JSON as JSON)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = [(k, v) for k, v in message.get("headers", []) if k.lower() != b"x-content-type-options"]
                message = {**message, "headers": [*headers, (b"x-content-type-options", b"nosniff")]}
            await send(message)

        await self.app(scope, receive, with_headers)


def create_app(factory: sessionmaker[Session], storage: Storage, dispatcher: Dispatcher, limits: Limits) -> FastAPI:
    """The FastAPI app over ``factory`` and ``storage``; ``dispatcher`` starts and stops with it."""
    # The router's routes go straight into the app's router: include_router nests it as a second level of route
    # matching, a third more Python calls for each request (cProfile of GET /api/leaderboard: 407 against 309).
    app = BoardApp(title="HINT-Bench hidden-label board", lifespan=lifespan, docs_url=None, redoc_url=None,
                   openapi_url=None, routes=list(router.routes))
    gate = UploadGate(quota_bytes=limits.storage_bytes, root=storage.root)
    app.state.board = BoardState(factory=factory, storage=storage, dispatcher=dispatcher, limits=limits, gate=gate)
    app.add_exception_handler(Refused, refused)  # type: ignore[arg-type]
    app.add_exception_handler(StarletteHTTPException, http_error)  # type: ignore[arg-type]
    app.add_exception_handler(RequestValidationError, bad_request)  # type: ignore[arg-type]
    app.add_exception_handler(Exception, unexpected)
    return app
