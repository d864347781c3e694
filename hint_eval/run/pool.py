"""Run the runner's per-model jobs in worker processes, one thread each, a job only after those it needs.

``hint-eval run --threads N`` with several models uses N single-threaded workers instead of one
process with N threads: the baselines' batched inference gains little from a second intra-op thread
at these sizes, while two models side by side keep both cores busy through prediction, latency
timing, writing and scoring. Each job computes the same thing as in the parent process, with the same
single thread, so the files it writes do not depend on how the jobs were scheduled.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from hint_eval.errors import EvalError

THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def _one_thread() -> None:
    """Worker initialiser: one intra-op thread for torch (and so for ONNX Runtime, which the baselines size from it)."""
    for name in THREAD_VARIABLES:
        os.environ[name] = "1"
    try:
        import torch
    except ModuleNotFoundError:  # the core install runs the heuristic without torch
        return
    torch.set_num_threads(1)


def run_jobs(fn: Callable[..., Any], jobs: Sequence[tuple[str, Sequence[str]]],
             arguments: Callable[[str, dict[str, Any]], tuple], workers: int,
             done: Callable[[str, Any], None] | None = None) -> dict[str, Any]:
    """``{name: fn(*arguments(name, results so far))}`` for each ``(name, needs)`` of ``jobs``, in ``workers`` workers.

    A job is started, in the order of ``jobs``, once every job it ``needs`` has finished and a worker
    is free; ``done`` is called in the parent as each one finishes. The first exception of a job is
    raised here (as its own class: the errors of :mod:`hint_eval.errors` survive pickling) once the jobs
    still running have finished; the jobs not yet started never start. A worker that dies (killed,
    e.g. for memory) is reported as an :class:`~hint_eval.errors.EvalError`.
    """
    results: dict[str, Any] = {}
    waiting = [(name, tuple(needs)) for name, needs in jobs]
    context = multiprocessing.get_context("spawn")  # no fork of a process that may hold torch's thread pool
    with ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_one_thread) as pool:
        running: dict[Future, str] = {}
        try:
            while waiting or running:
                ready = [job for job in waiting if all(n in results for n in job[1])]
                # no more than one job per worker is handed over: the executor queues extra ones where
                # they can no longer be cancelled, and they would run after a failure
                for name, needs in ready[: workers - len(running)]:
                    waiting.remove((name, needs))
                    running[pool.submit(fn, *arguments(name, results))] = name
                if not running:
                    raise ValueError(f"jobs {', '.join(n for n, _ in waiting)} need jobs that are not in the run")
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in finished:
                    results[running[future]] = future.result()
                    name = running.pop(future)
                    if done is not None:
                        done(name, results[name])
        except BrokenProcessPool:
            pool.shutdown(wait=True, cancel_futures=True)
            raise EvalError(
                f"a worker process stopped while running model(s) {', '.join(running.values())} (killed, e.g. for "
                f"lack of memory, or crashed), so the run was abandoned. Run again with --threads 1 (threads=1 from "
                f"Python) to run the models one after the other in this process.") from None
        except BaseException:
            # Jobs still running finish before this returns: a worker cannot be stopped cleanly in the
            # middle of a job (it may be writing a submission), so the error waits for at most one job
            # per other worker. Those not started are cancelled.
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return results
