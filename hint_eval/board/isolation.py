"""Run one function in a process of its own, under a memory limit and a wall-clock limit.

Every board job (validating and scoring a submission, rendering the board, opening the bundle)
gets a fresh process, so a job that dies, runs away or is killed takes nothing else with it.
On Linux the processes are forked from a fork server that has imported the scorer once
(``multiprocessing``'s ``forkserver``: a single-threaded process, so forking it is safe), so a
job starts in milliseconds; elsewhere they are spawned (a forked child of a process with macOS
system frameworks loaded can crash).

The limits, enforced by the parent that waits for the job:

- **memory**: the job's resident memory (``/proc/PID/statm``, imports included) is sampled
  every :data:`SAMPLE_S` seconds and the job is killed once it is over the limit. In the child,
  ``RLIMIT_AS`` is set to the address space it started with plus twice the limit, a backstop
  for a burst faster than the sampling (an allocation past it raises MemoryError, reported as
  the memory limit too). Linux only: elsewhere only the backstop applies, where the system
  enforces it.
- **time**: the job is killed once it has run for the limit.

Jobs run at the server's own priority, as the pool's workers did: at ``nice`` +5 they were
starved on the shared machine (one measurement at load 10: 2.3-4.5 s for a full-size job against
1.1-1.3 s). :func:`call` names the function as ``"module:function"``, so the parent
never imports what the job needs.
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib
import multiprocessing
import os
import pickle
import resource
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any, Literal

SAMPLE_S = 0.02
# A full-size 2.0 submission (540,000 rows) needed 250-275 MB and 3.5-10 s on the loaded 2-core VM
# (docs/benchmarks.md): the defaults leave it about 4x the memory and 30x the time.
DEFAULT_JOB_MEMORY_MB = 1024
DEFAULT_JOB_TIMEOUT_S = 300.0
_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096
_PR_SET_PDEATHSIG = 1

Kind = Literal["done", "error", "memory", "timeout", "crashed", "cancelled"]


@dataclass(frozen=True)
class JobLimits:
    """What one job may use: resident memory in MB and wall-clock seconds."""

    memory_mb: int = DEFAULT_JOB_MEMORY_MB
    timeout_s: float = DEFAULT_JOB_TIMEOUT_S


def host_limits(limits: JobLimits) -> JobLimits:
    """The limits of the board's own jobs (opening the bundle, rendering the board): at least 4 GB and 15 minutes.

    Their input is the host's release and the board's own results, not a team's file, so the
    per-submission limits (which a host may set low) do not apply; these only stop a runaway.
    """
    return JobLimits(memory_mb=max(limits.memory_mb, 4096), timeout_s=max(limits.timeout_s, 900.0))


@dataclass(frozen=True)
class Outcome:
    """How a job ended.

    ``kind``: ``done`` (``value`` is what the function returned), ``error`` (it raised:
    ``value`` is the exception, ``detail`` the traceback), ``memory`` or ``timeout`` (it crossed that limit and was
    stopped), ``crashed`` (the process died: killed from outside, a segfault; ``detail`` says
    how) or ``cancelled`` (the caller stopped it).
    """

    kind: Kind
    value: Any = None
    detail: str = ""
    peak_mb: float = 0.0
    seconds: float = 0.0
    pid: int = 0


def call(target: str, *args: Any) -> Any:
    """Run ``"module:function"`` with ``args`` (the import happens in the job's process)."""
    module, name = target.split(":")
    return getattr(importlib.import_module(module), name)(*args)


def rss_mb(pid: int) -> float:
    """Resident memory of process ``pid`` in MB (0 when it cannot be read: gone, or not Linux)."""
    try:
        with open(f"/proc/{pid}/statm", "rb") as handle:
            return int(handle.read().split()[1]) * _PAGE / 2**20
    except (OSError, IndexError, ValueError):
        return 0.0


def _address_space() -> int:
    """This process's address space in bytes (Linux), else 0."""
    try:
        with open("/proc/self/statm", "rb") as handle:
            return int(handle.read().split()[0]) * _PAGE
    except (OSError, IndexError, ValueError):
        return 0


def _confine(memory_mb: int) -> None:
    """In the job's process: die with the parent, no core files, the address-space backstop.

    SIGTERM and SIGINT are ignored (the parent stops the job with SIGKILL), so that a signal to the
    server's process group reaches the server alone.
    """
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):  # the parent (the fork server) gone: the job goes too
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    with contextlib.suppress(ValueError, OSError):
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    start = _address_space()
    if start:
        soft = start + 2 * memory_mb * 2**20
        _, hard = resource.getrlimit(resource.RLIMIT_AS)
        if hard == resource.RLIM_INFINITY or soft < hard:
            with contextlib.suppress(ValueError, OSError):
                resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _peak_self_mb() -> float:
    scale = 1 if sys.platform == "darwin" else 1024  # ru_maxrss: bytes on macOS, KiB on Linux
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale / 2**20


def _portable(exc: BaseException) -> BaseException:
    """``exc`` if it survives pickling (so the parent can raise it again), else a RuntimeError with its text."""
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:
        return RuntimeError(f"{type(exc).__name__}: {exc}")
    return exc


def _child(conn: Connection, target: str, args: tuple, memory_mb: int) -> None:
    """The job's process: run ``target`` and send back ``(kind, value, detail, peak MB)``."""
    _confine(memory_mb)
    try:
        message: tuple = ("done", call(target, *args), "")
    except MemoryError:
        message = ("memory", None, "MemoryError (the address-space backstop)")
    except BaseException as exc:  # reported to the parent, which logs it; nothing may escape unreported
        message = ("error", _portable(exc), traceback.format_exc())
    try:
        conn.send((*message, _peak_self_mb()))
    except MemoryError:
        conn.send(("memory", None, "MemoryError while sending the result", _peak_self_mb()))
    finally:
        conn.close()


def _context(preload: Sequence[str]) -> multiprocessing.context.BaseContext:
    if sys.platform.startswith("linux"):
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(list(preload))
        return context
    return multiprocessing.get_context("spawn")


class Isolator:
    """Starts one process per job and watches its limits; :meth:`run` blocks the calling thread until it ends."""

    def __init__(self, preload: Sequence[str] = ()) -> None:
        self.context = _context(preload)

    def run(self, target: str, args: tuple, limits: JobLimits, *, cancel: threading.Event | None = None,
            on_start: Callable[[int], None] | None = None) -> Outcome:
        """Run ``target(*args)`` in a new process under ``limits``; ``cancel`` set stops it (``cancelled``)."""
        receive, send = self.context.Pipe(duplex=False)
        process = self.context.Process(target=_child, args=(send, target, args, limits.memory_mb), daemon=True)
        started = time.monotonic()
        process.start()
        send.close()
        pid = int(process.pid or 0)
        if on_start is not None:
            on_start(pid)
        peak, kind, message = 0.0, None, None
        try:
            while True:
                if receive.poll(SAMPLE_S):
                    try:
                        message = receive.recv()
                    except (EOFError, OSError):  # the process died without a word
                        message = None
                    break
                peak = max(peak, rss_mb(pid))
                if peak > limits.memory_mb:
                    kind = "memory"
                elif time.monotonic() - started > limits.timeout_s:
                    kind = "timeout"
                elif cancel is not None and cancel.is_set():
                    kind = "cancelled"
                elif not process.is_alive() and not receive.poll(0):
                    break
                if kind is not None:
                    process.kill()
                    break
        finally:
            receive.close()
            process.join(timeout=30)
            if process.is_alive():  # pragma: no cover (a job that ignores SIGKILL cannot happen)
                process.kill()
                process.join(timeout=30)
        seconds = time.monotonic() - started
        if kind is not None:
            return Outcome(kind, peak_mb=peak, seconds=seconds, pid=pid)
        if message is None:
            return Outcome("crashed", detail=_how_it_ended(process.exitcode), peak_mb=peak, seconds=seconds, pid=pid)
        got, value, detail, child_peak = message
        return Outcome(got, value=value, detail=detail, peak_mb=max(peak, float(child_peak)), seconds=seconds,
                       pid=pid)


def _how_it_ended(exitcode: int | None) -> str:
    if exitcode is None:
        return "the process did not end"
    if exitcode < 0:
        try:
            return f"the process was killed by signal {signal.Signals(-exitcode).name}"
        except ValueError:
            return f"the process was killed by signal {-exitcode}"
    return f"the process exited with code {exitcode} before sending a result"
