"""Per-frame inference latency: batch size 1, timed forward calls after a warm-up, mean / p50 / p95 in ms.

The timed call is the model's own ``predict_proba`` on a one-window batch (what a robot calls
each frame). Torch's intra-op threads are set to 1 while timing (batch 1 gains nothing from
more, and the figures stay comparable on a shared machine) and restored afterwards.
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from hint_eval.api import Batch, Model
from hint_eval.scoring.results import MEASURED_BY
from schemas.kit.params import OneOf, Param

DEVICES = ("cpu", "gpu")
DEVICE = Param("device", OneOf(DEVICES), caller="measure",
               fix="'gpu' means CUDA; without it the latency is reported absent, not refused.")


@dataclass(frozen=True)
class Latency:
    """Timing of one model on one device (``available`` False: the device is absent, no figures)."""

    device: str
    available: bool
    runs: int = 0
    mean_ms: float = float("nan")
    p50_ms: float = float("nan")
    p95_ms: float = float("nan")
    reason: str = ""

    def meta_entry(self) -> dict[str, Any]:
        """The meta.json ``latency`` item (schemas/submission-meta.schema.json)."""
        return {"device": self.device, "mean_ms": round(self.mean_ms, 5), "p50_ms": round(self.p50_ms, 5),
                "p95_ms": round(self.p95_ms, 5), "batch_size": 1, "measured_by": MEASURED_BY}


def gpu_available() -> tuple[bool, str]:
    """(True, name) when a CUDA device is usable, else (False, why)."""
    try:
        import torch
    except ImportError:
        return False, "torch is not installed"
    if not torch.cuda.is_available():
        return False, "no CUDA device on this machine"
    return True, torch.cuda.get_device_name(0)


def hardware() -> str:
    """A one-line description of this machine (CPU model and core count, GPU if any)."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import os

    ok, gpu = gpu_available()
    return f"{cpu}, {os.cpu_count()} logical cores" + (f", GPU {gpu}" if ok else ", no GPU")


def time_calls(fn: Callable[[Batch], Any], batch: Batch, runs: int, warmup: int, sync: Callable[[], None] | None = None,
               ) -> np.ndarray:
    """Seconds of each of ``runs`` calls ``fn(batch)`` after ``warmup`` untimed calls."""
    for _ in range(warmup):
        fn(batch)
    out = np.empty(runs)
    clock = time.perf_counter
    for i in range(runs):
        start = clock()
        fn(batch)
        if sync is not None:
            sync()
        out[i] = clock() - start
    return out


def summarise(device: str, seconds: np.ndarray) -> Latency:
    """Mean, p50 and p95 of ``seconds`` in ms."""
    ms = seconds * 1e3
    return Latency(device, True, len(ms), float(ms.mean()), float(np.percentile(ms, 50)), float(np.percentile(ms, 95)))


def _torch_or_none() -> Any:
    try:
        import torch
    except ModuleNotFoundError:
        return None
    return torch


def one_window(batch: Batch, index: int = 0) -> Batch:
    """Batch size 1 view of window ``index`` of ``batch`` (contiguous copies)."""
    return {k: np.ascontiguousarray(v[index : index + 1]) for k, v in batch.items()}


def measure(model: Model, batch: Batch, device: str = "cpu", runs: int = 10_000, warmup: int = 500,
            fn: Callable[[Batch], Any] | None = None) -> Latency:
    """Latency of ``model.predict_proba`` (or ``fn``) at batch size 1 on ``device``; absent devices are reported."""
    DEVICE.check(device, ValueError)
    one = one_window(batch)
    sync = None
    if device == "gpu":
        ok, why = gpu_available()
        if not ok:
            return Latency("gpu", False, reason=why)
        if "gpu" not in getattr(model, "devices", ("cpu",)):
            return Latency("gpu", False, reason=f"model {model.name!r} runs only on {', '.join(model.devices)}")
        import torch

        model.to("gpu")
        sync = torch.cuda.synchronize
    torch = _torch_or_none()  # the heuristic runs without torch (core install)
    threads = torch.get_num_threads() if torch is not None else 1
    if torch is not None:
        torch.set_num_threads(1)
    try:
        seconds = time_calls(fn or model.predict_proba, one, runs, warmup, sync)
    finally:
        if torch is not None:
            torch.set_num_threads(threads)
        if device == "gpu":
            model.to("cpu")
    return summarise(device, seconds)
