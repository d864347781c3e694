"""The audit's probe: a small gradient-boosted classifier, fit in parallel processes with the same figures.

Each probe of :mod:`generator.release.audit.features` (and the commitment probe of
:mod:`generator.release.audit.commitment`) is scikit-learn's ``HistGradientBoostingClassifier``
with fixed settings and no early stopping, on one OpenMP thread, so the same data give the same
figures. The fits are independent: :func:`probe_pool` runs them in forked processes, and
:func:`submit_fits` hands them over so that the caller can do other work (simulate the audit's
ground truth) while they run.

The core lives in the generator because the release build runs it as a gate before it writes the
manifest, and the generator may import none of the other packages; ``hint-data audit`` calls the
same functions (docs/design.md section 1's one lazy ``hint_data -> generator`` path). It needs
only numpy and scikit-learn.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import sys
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Any

import numpy as np

from generator.errors import ReleaseError
from generator.release.audit.features import PROBES

PROBE_SETTINGS: dict[str, Any] = {"max_iter": 100, "learning_rate": 0.1, "max_leaf_nodes": 15,
                                  "min_samples_leaf": 10, "l2_regularization": 1.0, "early_stopping": False}


def _classifier(seed: int) -> Any:
    try:
        from sklearn.ensemble import HistGradientBoostingClassifier
    except ImportError:
        raise ReleaseError("the shortcut audit needs scikit-learn, which is not installed. Install it with "
                           "pip install 'hint-bench[audit]' (or pip install scikit-learn) and run again.") from None
    return HistGradientBoostingClassifier(random_state=seed, **PROBE_SETTINGS)


def fit_predict(x_train: np.ndarray, y_train: np.ndarray, x_eval: dict[str, np.ndarray], seed: int
                ) -> dict[str, np.ndarray]:
    """Fit one probe and predict each evaluation split's rows, on one OpenMP thread.

    One thread keeps the figures identical whatever the machine (the data card holds them, and a
    release regenerates byte for byte) and is also the fastest here: on a shared 2-core machine two
    OpenMP threads made one small fit 30 times slower (busy-waiting threads).
    """
    from threadpoolctl import threadpool_limits

    def clean(x: np.ndarray) -> np.ndarray:
        x = np.where(np.isfinite(x), x, np.nan)
        x[:, empty] = 0.0
        return x

    empty = ~np.isfinite(x_train).any(axis=0)  # a cue never seen in training (a landmark always hidden) says nothing
    model = _classifier(seed)
    with threadpool_limits(limits=1, user_api="openmp"):
        model.fit(clean(x_train), y_train)
        return {split: model.predict(clean(x)) if len(x) else np.zeros(0, y_train.dtype) for split, x in x_eval.items()}


def probe_workers(workers: int | None = None) -> int:
    """How many processes fit the probes: ``workers``, or by default the cores, at most one per probe."""
    n = workers if workers is not None else (os.cpu_count() or 1)
    return max(1, min(int(n), len(PROBES) + 1))


def _import_sklearn() -> None:
    with contextlib.suppress(ImportError):  # _classifier says how to install it, in the job's result
        import sklearn.ensemble  # noqa: F401  (seconds: scipy.stats comes with it)


def probe_pool(workers: int | None = None) -> Executor | None:
    """A pool of :func:`probe_workers` processes for :func:`submit_fits` (None for one: fits run here).

    Its processes start at once and import scikit-learn, so that created before the tables are read
    the import runs beside the reading. They are forked rather than spawned (a spawned process re-runs
    the caller's unguarded ``__main__`` script), so there is a pool only on Linux: elsewhere (macOS)
    fork is unsafe and the probes fit in the calling process, with the same figures.
    """
    n = probe_workers(workers)
    # macOS offers fork too, but a forked child of a process with system frameworks loaded can crash
    if n <= 1 or not sys.platform.startswith("linux"):
        return None
    pool = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("fork"),
                               initializer=_import_sklearn)
    pool.submit(int)  # starts every process now (a fork pool starts all of them on the first job)
    return pool


Job = tuple[np.ndarray, np.ndarray, dict[str, np.ndarray], int]
"""One fit: training features, training labels, the features of each evaluation split, the seed."""


def submit_fits(jobs: list[Job], pool: Executor | None) -> Callable[[], list[dict[str, np.ndarray]]]:
    """Start :func:`fit_predict` of every job in ``pool`` (biggest first, so the workers finish together); return
    the function that waits for their predictions, in job order. Without a pool the fits run when it is called.
    Each fit is deterministic on one thread, so either way the predictions are the same."""
    if pool is None:
        return lambda: [fit_predict(*job) for job in jobs]
    order = sorted(range(len(jobs)), key=lambda k: -jobs[k][0].size)
    futures = {k: pool.submit(fit_predict, *jobs[k]) for k in order}
    return lambda: [futures[k].result() for k in range(len(jobs))]
