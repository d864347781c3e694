"""``hint-eval serve``: open the database and the scoring bundle, then run the app on uvicorn.

The listening socket is bound before anything else starts, so a port in use is a one-line
error, and ``--port 0`` picks a free port (the first line printed names it).
"""

from __future__ import annotations

import logging
import socket
import sys
from dataclasses import dataclass
from pathlib import Path

from hint_eval.board.errors import BoardError


@dataclass(frozen=True)
class ServeOptions:
    """The options of ``hint-eval serve``."""

    data: str
    db: str
    host: str = "127.0.0.1"
    port: int = 8000
    storage: Path = Path("board-storage")
    daily_limit: int = 5
    max_upload_mb: float = 300.0
    workers: int = 2
    bootstrap: int = 1000
    seed: int = 0
    hold_s: float = 0.0


def _bind(host: str, port: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise BoardError(f"cannot listen on {host}:{port} ({exc.strerror}). Expected a free port on an address of "
                         "this machine: choose another --port (0 picks a free one) or stop what uses it.") from None
    sock.listen(2048)
    sock.set_inheritable(True)
    return sock


def serve(options: ServeOptions) -> None:
    """Run the board until interrupted (Ctrl-C or SIGTERM stop it cleanly; a crash loses nothing)."""
    try:
        import uvicorn

        from hint_eval.board.app import create_app
        from hint_eval.board.db import BoardRow, make_engine, sessions, shown_url, transaction
        from hint_eval.board.deps import Limits
        from hint_eval.board.storage import Storage
        from hint_eval.board.worker import Dispatcher, QueueSettings, call, new_pool
    except ImportError as exc:
        from hint_eval.board.errors import missing_extra

        raise missing_extra(exc) from None

    sock = _bind(options.host, options.port)
    engine = make_engine(options.db)
    factory = sessions(engine)
    storage = Storage(options.storage)
    with factory() as session:
        secret = session.get(BoardRow, 1).secret  # type: ignore[union-attr]
    pool = new_pool(options.workers, options.data)
    try:
        info = pool.submit(call, "hint_eval.board.jobs:bundle_info", options.data, secret).result()
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    with transaction(factory) as session:
        row = session.get(BoardRow, 1)
        assert row is not None
        if row.data_version is None:
            row.data_version, row.config_digest = info.version, info.config_digest
        elif (row.data_version, row.config_digest or "") != (info.version, info.config_digest):
            pool.shutdown(wait=False, cancel_futures=True)
            raise BoardError(
                f"the board database {shown_url(options.db)} belongs to release {row.data_version} (config digest "
                f"{row.config_digest}), but --data {options.data} is release {info.version} (digest "
                f"{info.config_digest}). Serve the release the board was started with, or give a new --db for a "
                "new challenge.")
    settings = QueueSettings(workers=options.workers, bootstrap=options.bootstrap, seed=options.seed,
                             hold_s=options.hold_s)
    dispatcher = Dispatcher(factory, storage, info, settings, pool)
    limits = Limits(daily=options.daily_limit, upload_bytes=int(options.max_upload_mb * 2**20))
    app = create_app(factory, storage, dispatcher, limits)
    host, port = sock.getsockname()[:2]
    print(f"HINT-Bench board for dataset {info.version} on http://{host}:{port} (public half "
          f"{info.episodes['public']} test episodes, private half {info.episodes['private']}; "
          f"{options.daily_limit} submissions per team per day; uploads up to {options.max_upload_mb:g} MiB; "
          f"database {shown_url(options.db)}; storage {storage.root})", flush=True)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(asctime)s %(levelname)s %(message)s")
    config = uvicorn.Config(app, log_level="info", access_log=False, timeout_graceful_shutdown=5)
    uvicorn.Server(config).run(sockets=[sock])
