"""Run a release's chunks: in this process, in local worker processes, or as Ray tasks.

The chunk work itself is :func:`generator.release.build.simulate.run_chunk`; this module only decides
where it runs, above both the local pool and :mod:`generator.release.build.ray_executor` (so neither of
those imports the other).
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from generator.release.build.ray_executor import run_chunks_ray
from generator.release.build.simulate import Chunk, Recorder, run_chunk, window_size
from schemas.kit.params import OneOf, Param

EXECUTORS: tuple[str, ...] = ("local", "ray")
EXECUTOR = Param("executor", OneOf(EXECUTORS), caller="run_chunks",
                 fix="Pass --executor local (worker processes) or ray (Ray tasks: the 'scale' extra).")


def _init_worker() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def start_method() -> str:
    """How the local executor starts its workers: fork on Linux (no re-import), spawn elsewhere.

    macOS offers fork too, but a forked child of a process with system frameworks loaded can crash,
    so there (and on Windows) the workers are spawned; the chunks come out the same either way.
    """
    return "fork" if sys.platform.startswith("linux") else "spawn"


def run_chunks(chunks: list[Chunk], recorder: Recorder | None, config: dict[str, Any], workers: int,
               world: str = "default", executor: str = "local", address: str | None = None
               ) -> Iterator[tuple[int, dict[str, Any]]]:
    """Yield ``(index, result)`` for every chunk as it completes.

    ``executor`` is ``"local"`` (worker processes on this machine; in-process when ``workers == 1``) or
    ``"ray"`` (Ray tasks on a local Ray instance, or on the cluster at ``address``). Either way at most
    :func:`window_size` chunks are in flight, so memory does not grow with the number of chunks, and the
    results do not depend on the executor: each chunk is computed by :func:`run_chunk` alone.
    """
    if executor == "ray":
        yield from run_chunks_ray(chunks, recorder, config, workers, address, world)
        return
    EXECUTOR.check(executor, ValueError)
    if workers <= 1 or len(chunks) <= 1:
        for i, chunk in enumerate(chunks):
            yield i, run_chunk(chunk, recorder, config, world)
        return
    context = multiprocessing.get_context(start_method())
    pool = ProcessPoolExecutor(max_workers=min(workers, len(chunks)), mp_context=context, initializer=_init_worker)
    todo = iter(enumerate(chunks))
    pending: dict[Future[dict[str, Any]], int] = {}

    def top_up() -> None:
        for i, chunk in todo:
            pending[pool.submit(run_chunk, chunk, recorder, config, world)] = i
            if len(pending) >= window_size(workers):
                return

    try:
        top_up()
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                i = pending.pop(future)
                top_up()  # before handing the result over, so the workers keep going while the parent writes
                yield i, future.result()
    except BaseException:
        # Ctrl-C or a failed chunk: stop the workers now rather than after their current chunk.
        for process in list(getattr(pool, "_processes", {}).values()):
            process.terminate()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
