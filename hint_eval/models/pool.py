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
from typing import Any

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

    A job is started, in the order of ``jobs``, once every job it ``needs`` has finished; ``done`` is
    called in the parent as each one finishes. The first exception of a job is raised here after the
    jobs not yet started are cancelled.
    """
    results: dict[str, Any] = {}
    waiting = [(name, tuple(needs)) for name, needs in jobs]
    context = multiprocessing.get_context("spawn")  # no fork of a process that may hold torch's thread pool
    with ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=_one_thread) as pool:
        running: dict[Future, str] = {}
        try:
            while waiting or running:
                for name, needs in [job for job in waiting if all(n in results for n in job[1])]:
                    waiting.remove((name, needs))
                    running[pool.submit(fn, *arguments(name, results))] = name
                if not running:
                    raise ValueError(f"jobs {', '.join(n for n, _ in waiting)} need jobs that are not in the run")
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in finished:
                    name = running.pop(future)
                    results[name] = future.result()
                    if done is not None:
                        done(name, results[name])
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return results
