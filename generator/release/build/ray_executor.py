"""Run a release's chunks as Ray tasks: on a local Ray instance, or on a cluster (``--address``).

The seam is :func:`generator.release.build.executors.run_chunks`: each task runs the same
:func:`~generator.release.build.simulate.run_chunk` as a local worker, and the parent process writes
the results with the same writer, so a Ray build is byte-identical to a local one (same machine
and package versions). Ray is an optional extra (``pip install 'hint-bench[scale]'``) and is
imported only here.
"""

from __future__ import annotations

import logging
import socket
from collections.abc import Iterator
from typing import Any

from generator.errors import GeneratorError, ReleaseError
from generator.release.build.simulate import Chunk, Recorder, run_chunk, window_size
from schemas.kit.params import Matches, Param

INSTALL_HINT = "pip install 'hint-bench[scale]'"
ADDRESS = Param("address", Matches(r"(ray://)?.+:\d+|auto", "host:port of a Ray cluster, or 'auto'"),
                caller="build_release",
                fix="Pass the address that 'ray start --head' printed (for example 10.0.0.5:6379), or 'auto' on a "
                    "node of the cluster.")


def import_ray() -> Any:
    """The ``ray`` module, or a :class:`ReleaseError` that names the extra to install."""
    try:
        import ray
    except ImportError:
        raise ReleaseError(f"--executor ray needs Ray, which is not installed. Install the optional extra "
                           f"({INSTALL_HINT}, or pip install -c constraints.txt ray) or use --executor local."
                           ) from None
    return ray


def _check_reachable(address: str) -> None:
    """Refuse an address whose port does not answer within seconds (Ray itself retries for minutes)."""
    if address == "auto":
        return  # Ray looks for the cluster of this node and says so at once when there is none
    ADDRESS.check(address, ReleaseError)
    host, _, port = address.removeprefix("ray://").rpartition(":")
    try:
        socket.create_connection((host, int(port)), timeout=5).close()
    except OSError as exc:
        raise ReleaseError(f"no Ray cluster answers at {address} ({exc.strerror or exc}). Start one with 'ray start "
                           f"--head' on the head node and pass the address it prints, or leave --address out for a "
                           f"local Ray instance.") from None


# Ray starts its workers at nice 15 so that its daemons stay responsive on a busy node; a local build then
# loses the CPU to any other job while the local executor's workers run at the default priority. A local
# Ray instance started here gives its workers the same priority as the local executor's.
LOCAL_SYSTEM_CONFIG: dict[str, Any] = {"worker_niceness": 0}


def _start(ray: Any, workers: int, address: str | None) -> bool:
    """Connect to Ray; return True when this call started it (and so must shut it down)."""
    if address is not None:
        _check_reachable(address)
    if ray.is_initialized():
        return False  # the caller's own Ray session: use it as it is
    kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": logging.WARNING,
                              "log_to_driver": True, "configure_logging": False}
    if address is None:
        kwargs["num_cpus"] = workers
        kwargs["_system_config"] = LOCAL_SYSTEM_CONFIG
    else:
        kwargs["address"] = address
    try:
        ray.init(**kwargs)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        where = f"the Ray cluster at {address!r}" if address else "a local Ray instance"
        fix = ("Check that 'ray start --head' runs there and that ADDR is its host:port (or 'auto' on a "
               "cluster node)" if address else "Check that /tmp is writable and ports are free, or use "
               "--executor local")
        raise ReleaseError(f"cannot connect to {where}: {str(exc).strip().splitlines()[0] if str(exc) else exc!r}. "
                           f"{fix}.") from None
    return True


def _slots(ray: Any, workers: int, address: str | None) -> int:
    if address is None:
        return workers
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def _get(ray: Any, ref: Any, chunk: Chunk) -> dict[str, Any]:
    """The result of a task; a task that failed for another reason than a project error (a worker that
    died, an import that failed on a node) becomes one paragraph instead of Ray's traceback."""
    try:
        return ray.get(ref)
    except GeneratorError:
        raise  # Ray re-raises the task's own exception type: the message is already the project's
    except ray.exceptions.RayError as exc:
        cause = getattr(exc, "cause", None) or exc  # a RayTaskError carries the task's own exception
        text = next((line for line in str(cause).splitlines() if line.strip()), "").strip()[:300]
        raise ReleaseError(f"a Ray task failed on a chunk of the {chunk.split} split ({type(cause).__name__}: "
                           f"{text}). The partial release was removed. Check that every node has "
                           f"hint-bench installed with the same versions (pip install -c constraints.txt "
                           f"'hint-bench[scale]') and enough memory; Ray's logs are in /tmp/ray/session_latest/logs."
                           ) from None


def run_chunks_ray(chunks: list[Chunk], recorder: Recorder | None, config: dict[str, Any], workers: int,
                   address: str | None, world: str = "default") -> Iterator[tuple[int, dict[str, Any]]]:
    """Yield ``(index, result)`` for every chunk as its Ray task completes.

    ``workers`` is the number of CPUs of a local Ray instance; with ``address`` the cluster's CPUs are
    used. At most :func:`~generator.release.build.simulate.window_size` tasks are in flight, so the object
    store holds a bounded number of results whatever the release's size.
    """
    ray = import_ray()
    started = _start(ray, workers, address)
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(run_chunk)
        config_ref = ray.put(config)  # sent once, not once per task
        todo = iter(enumerate(chunks))
        pending: dict[Any, int] = {}
        window = window_size(_slots(ray, workers, address))

        def top_up() -> None:
            for i, chunk in todo:
                pending[task.remote(chunk, recorder, config_ref, world)] = i
                if len(pending) >= window:
                    return

        try:
            top_up()
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                ref = done[0]
                i = pending.pop(ref)
                result = _get(ray, ref, chunks[i])
                del ref, done
                top_up()
                yield i, result
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
    finally:
        if started:
            ray.shutdown()

