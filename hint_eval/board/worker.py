"""The scoring queue: claim queued submissions, score them in worker processes, record the outcome.

The database is the queue. A dispatcher thread in the server claims a ``queued`` submission by
switching it to ``scoring`` in one transaction (an UPDATE guarded by the old status, so two
servers never claim the same row), hands a :class:`~hint_eval.board.specs.Job` to a process
pool, and records the outcome in another transaction. A server killed mid-scoring leaves the
row in ``scoring``; the next start puts it back to ``queued`` and scores it again. A worker
process that dies (out of memory, killed) breaks the pool: its job is queued again, up to
:data:`MAX_ATTEMPTS` tries, and a new pool is started.

Worker processes are spawned (not forked from a threaded server) and import the scorer
themselves: :func:`call` names its target as ``"module:function"``, so the API process never
loads pandas or the scorer.
"""

from __future__ import annotations

import importlib
import logging
import multiprocessing
import threading
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session, sessionmaker

from hint_eval.board.db import BoardRow, Submission, Team, now, transaction
from hint_eval.board.specs import BoardSpec, BundleInfo, EntryRef, Job
from hint_eval.board.storage import Storage

log = logging.getLogger("hint_eval.board")
MAX_ATTEMPTS = 3
POLL_S = 1.0


def call(target: str, *args: Any) -> Any:
    """Run ``"module:function"`` with ``args`` (in a worker process: the import happens there)."""
    module, name = target.split(":")
    return getattr(importlib.import_module(module), name)(*args)


def new_pool(workers: int, bundle: str) -> ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes, each loading the test set once."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=call, initargs=("hint_eval.board.jobs:warm_up", bundle))


@dataclass
class BoardCache:
    """The last rendered board, served as it is (so GET /api/leaderboard never touches the database)."""

    json: bytes = b""
    html: bytes = b""


@dataclass(frozen=True)
class QueueSettings:
    """How submissions are scored."""

    workers: int = 2
    bootstrap: int = 1000
    seed: int = 0
    hold_s: float = 0.0


class Dispatcher:
    """Moves submissions from ``queued`` to a final status, and keeps :attr:`cache` up to date."""

    def __init__(self, factory: sessionmaker[Session], storage: Storage, info: BundleInfo,
                 settings: QueueSettings, pool: ProcessPoolExecutor | None = None) -> None:
        self.factory = factory
        self.storage = storage
        self.info = info
        self.settings = settings
        self.pool = pool or new_pool(settings.workers, info.root)
        self.cache = BoardCache()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._slots = threading.Semaphore(settings.workers)
        self._lock = threading.Lock()
        self._building = False
        self._dirty = False
        self._revealed: bool | None = None
        self._thread = threading.Thread(target=self._loop, name="board-dispatcher", daemon=True)

    # ---- life cycle ------------------------------------------------------------------------------------------------
    def start(self) -> None:
        """Requeue what a previous run left in ``scoring``, load the last board, start dispatching."""
        with transaction(self.factory) as session:
            left = session.execute(update(Submission).where(Submission.status == "scoring")
                                   .values(status="queued", started_at=None)).rowcount
        if left:
            log.warning("requeued %d submission(s) left in 'scoring' by the previous run", left)
        self.storage.clean_tmp()
        board = self.storage.board
        if (board / "leaderboard.json").is_file() and (board / "index.html").is_file():
            self.cache = BoardCache((board / "leaderboard.json").read_bytes(), (board / "index.html").read_bytes())
        self._revealed = self._is_revealed()
        self.rebuild(wait=not self.cache.json)
        self._thread.start()

    def stop(self) -> None:
        """Stop claiming; running jobs are abandoned and scored again on the next start."""
        self._stop.set()
        self._wake.set()
        self._thread.join(timeout=5)
        self.pool.shutdown(wait=False, cancel_futures=True)

    def notify(self) -> None:
        """A submission was queued: look at the queue now rather than at the next poll."""
        self._wake.set()

    # ---- the loop --------------------------------------------------------------------------------------------------
    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                revealed = self._is_revealed()
                if revealed != self._revealed:  # 'hint-eval board reveal' ran in another process
                    self._revealed = revealed
                    self.rebuild()
                while self._slots.acquire(blocking=False):
                    job = self._claim()
                    if job is None:
                        self._slots.release()
                        break
                    self._submit(job)
            except Exception:  # a database hiccup must not end the loop; the next poll retries
                log.exception("board dispatcher: poll failed; retrying")
            self._wake.wait(POLL_S)
            self._wake.clear()

    def _is_revealed(self) -> bool:
        with self.factory() as session:
            return session.scalar(select(BoardRow.revealed_at).where(BoardRow.id == 1)) is not None

    def _claim(self) -> Job | None:
        with transaction(self.factory) as session:
            candidate = session.scalar(select(Submission).where(Submission.status == "queued")
                                       .order_by(Submission.created_at, Submission.id).limit(1))
            if candidate is None:
                return None
            claimed = session.execute(
                update(Submission).where(Submission.id == candidate.id, Submission.status == "queued")
                .values(status="scoring", started_at=now(), attempts=Submission.attempts + 1)
            ).rowcount
            if not claimed:  # another server took it between the two statements
                return None
            secret = session.scalar(select(BoardRow.secret).where(BoardRow.id == 1))
        meta = self.storage.meta(candidate.id)
        return Job(submission_id=candidate.id, predictions=str(self.storage.predictions(candidate.id,
                                                                                       candidate.file_name)),
                   meta=str(meta) if meta.is_file() else None, bundle=self.info.root, secret=str(secret),
                   results_dir=str(self.storage.results(candidate.id)), bootstrap=self.settings.bootstrap,
                   seed=self.settings.seed, hold_s=self.settings.hold_s)

    def _submit(self, job: Job) -> None:
        try:
            future = self.pool.submit(call, "hint_eval.board.jobs:run_job", job)
        except RuntimeError:  # the pool is shut down (server stopping) or broken: give the job back
            self._retry_or_fail(job, "the worker pool was not available")
            self._slots.release()
            self._renew_pool()
            return
        future.add_done_callback(lambda f: self._finish(job, f))

    def _finish(self, job: Job, outcome: Future) -> None:
        try:
            error = outcome.exception()
            if isinstance(error, BrokenProcessPool):
                self._retry_or_fail(job, "the worker process running it stopped (killed or out of memory)")
                self._renew_pool()
            elif error is not None:
                log.error("board: scoring %s raised", job.submission_id, exc_info=error)
                self._record(job.submission_id, {"status": "failed",
                                                 "error": f"internal error while scoring: {type(error).__name__}; "
                                                          "the host's log has the details"})
            else:
                result = outcome.result()
                self._record(job.submission_id, result)
                if result.get("status") == "scored":
                    self.rebuild()
        except Exception:
            log.exception("board: could not record the outcome of %s; it is scored again on restart",
                          job.submission_id)
        finally:
            self._slots.release()
            self._wake.set()

    def _retry_or_fail(self, job: Job, why: str) -> None:
        with transaction(self.factory) as session:
            row = session.get(Submission, job.submission_id)
            if row is None or row.status != "scoring":
                return
            if row.attempts >= MAX_ATTEMPTS:
                row.status, row.finished_at = "failed", now()
                row.error = f"{why}, {row.attempts} times; not tried again. Tell the host."
            else:
                row.status, row.started_at = "queued", None

    def _renew_pool(self) -> None:
        if self._stop.is_set():
            return
        with self._lock:
            old = self.pool
            if getattr(old, "_broken", False):
                self.pool = new_pool(self.settings.workers, self.info.root)
                old.shutdown(wait=False, cancel_futures=True)

    def _record(self, submission_id: str, result: dict[str, Any]) -> None:
        with transaction(self.factory) as session:
            row = session.get(Submission, submission_id)
            if row is None or row.status != "scoring":
                return  # requeued meanwhile (another server's restart): its new run records it
            row.status = result["status"]
            row.finished_at = now()
            row.problems = result.get("problems")
            row.error = result.get("error")
            row.public_scores = result.get("public")
            row.private_scores = result.get("private")
            row.public_rank_score = result.get("public_rank_score")
            if result.get("model"):
                row.model = str(result["model"])[:200]

    # ---- the board -------------------------------------------------------------------------------------------------
    def rebuild(self, wait: bool = False) -> None:
        """Render the board again in a worker (coalesced: at most one build runs, one more waits)."""
        with self._lock:
            if self._building:
                self._dirty = True
                return
            self._building = True
        try:
            future = self.pool.submit(call, "hint_eval.board.standings:build_board", self.board_spec())
        except Exception:
            with self._lock:
                self._building = False
            raise
        future.add_done_callback(self._built)
        if wait:
            future.exception()

    def _built(self, future: Future) -> None:
        error = future.exception()
        if error is None:
            payload, page = future.result()
            self.cache = BoardCache(payload, page)
        else:
            log.error("board: rendering the board failed; the last one stays up", exc_info=error)
        with self._lock:
            self._building = False
            again, self._dirty = self._dirty, False
        if again:
            self.rebuild()

    def board_spec(self) -> BoardSpec:
        """Each team's best public submission, and whether the private half is revealed."""
        with self.factory() as session:
            revealed = session.scalar(select(BoardRow.revealed_at).where(BoardRow.id == 1)) is not None
            rows = session.execute(
                select(Submission, Team.name).join(Team, Team.id == Submission.team_id)
                .where(Submission.status == "scored")
                .order_by(Team.name, Submission.public_rank_score.desc().nulls_last(), Submission.created_at)
            ).all()
            total = session.scalar(select(func.count()).select_from(Submission)) or 0
        best: dict[str, EntryRef] = {}
        for sub, team in rows:
            if team in best:
                continue
            best[team] = EntryRef(team=team, submission_id=sub.id, model=sub.model,
                                  submitted_at=sub.created_at.isoformat(timespec="seconds"),
                                  results_dir=str(self.storage.results(sub.id)), public=sub.public_scores or {},
                                  private=sub.private_scores)
        return BoardSpec(version=self.info.version, revealed=revealed, entries=tuple(best.values()),
                         out_dir=str(self.storage.board), episodes=self.info.episodes,
                         bootstrap=self.settings.bootstrap, seed=self.settings.seed,
                         updated_at=f"{now().isoformat(timespec='seconds')} ({total} submissions)")
