"""What the learned baselines share: saving, loading, shipped weights and fast inference.

A :class:`TorchBaseline` wraps a network whose ``forward(*inputs)`` maps the raw windows
(``lidar`` and/or ``skeleton`` float32, then ``valid`` as float32) to class probabilities.
Inference runs through ONNX Runtime (the network is exported in memory on first use) and
falls back to a frozen TorchScript trace when onnxruntime is not installed; ``eager_reference``
runs the same weights in plain eager PyTorch, the reference of the latency ratios.
Training lives in :mod:`baselines.training`.
"""

from __future__ import annotations

import io
import json
import platform
import warnings
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

import schemas
from baselines.shipped import CODE_URL, shipped_weights
from baselines.training import TRAIN_DEFAULTS
from hint_eval.api import Batch, Model, ModelLoadError, last_frames
from schemas.kit.atomic import write_atomically, write_bytes_atomically
from schemas.kit.params import Interval, OneOf, Param
from schemas.kit.version import package_version

FORMAT_VERSION = 1
BACKENDS = ("onnx", "jit", "eager")
BACKEND = Param("backend", OneOf(BACKENDS),  # the caller names the model class
                fix="'onnx' runs ONNX Runtime, 'jit' a frozen TorchScript trace, 'eager' plain PyTorch.")
DEVICE = Param("device", OneOf(("cpu", "gpu")), fix="'gpu' runs on CUDA.")


# The frames of history a network sees is a hyper-parameter too ("window"): the class's ``window`` is
# that of weights whose config names none (every 1.0 and 2.0 weight file), ``defaults`` may train
# another, and the saved config records it. At most the 30 frames of a trigger snapshot.
WINDOW = Param("window", Interval(int, 1, int(schemas.layout()["window"])),
               fix="It is the frames of history the network sees, the current frame included (at most the 30 of "
                   "a trigger snapshot).")


class TorchBaseline(Model):
    """Base of the five learned baselines. Subclasses set ``name``, ``modality``, ``window``,
    ``defaults`` (hyper-parameters) and implement :meth:`build_net` and :meth:`loss`.

    An instance's :attr:`window` is its config's ``window`` when it has one (``defaults`` or the
    caller's), else the class's.
    """

    defaults: ClassVar[dict[str, Any]] = {}
    backend: ClassVar[str] = "onnx"
    batch_windows: ClassVar[int] = 16384  # ONNX Runtime runs these small networks a little faster in big batches
    code_url: ClassVar[str] = CODE_URL
    devices: ClassVar[tuple[str, ...]] = ("cpu", "gpu")

    def __init__(self, **config: Any) -> None:
        known = self.hyper_parameters()
        unknown = sorted(set(config) - known)
        if unknown:
            raise ValueError(f"unknown hyper-parameter(s) for {self.name}: {', '.join(unknown)}; "
                             f"known: {', '.join(sorted(known))}")
        self.cfg: dict[str, Any] = {**self.defaults, **config}
        if "window" in self.cfg:
            self.cfg["window"] = WINDOW.check(self.cfg["window"], ValueError, caller=type(self).__name__)
            self.window = self.cfg["window"]
        torch.manual_seed(int(self.cfg.get("init_seed", 0)))
        self.net: nn.Module = self.build_net().eval()
        self.fitted = False
        self.training_info: dict[str, Any] = {}
        self.device = "cpu"
        self._backend = self.backend
        self._compiled: dict[Any, Any] = {}

    @classmethod
    def hyper_parameters(cls) -> set[str]:
        """The config keys this model takes: its ``defaults``, the training loop's and ``window``."""
        return {*cls.defaults, *TRAIN_DEFAULTS, "window"}

    # ---- subclass hooks ---------------------------------------------------------------------
    def build_net(self) -> nn.Module:
        """A fresh network for ``self.cfg``."""
        raise NotImplementedError

    def loss(self, net: nn.Module, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """The training loss of one batch (``batch`` from :class:`hint_data.torch_data.WindowDataset`)."""
        logits = net.logits(*self.torch_inputs(batch))["intent"]
        return nn.functional.cross_entropy(logits, batch["label"])

    def fit_stats(self, train: Any) -> None:
        """Fit the network's input standardisation on the training split (``net.set_stats``)."""
        self.net.set_stats(train)

    # ---- inputs -----------------------------------------------------------------------------
    @property
    def input_keys(self) -> tuple[str, ...]:
        return {"lidar": ("lidar",), "skeleton": ("skeleton",), "both": ("lidar", "skeleton")}[self.modality]

    def numpy_inputs(self, batch: Batch) -> list[np.ndarray]:
        """The network's inputs for a prediction batch: the last ``window`` frames, float32, valid as float."""
        cut = last_frames(batch, self.window, (*self.input_keys, "valid"))
        arrays = [np.ascontiguousarray(cut[k], dtype=np.float32) for k in self.input_keys]
        arrays.append(np.ascontiguousarray(cut["valid"], dtype=np.float32))
        return arrays

    def torch_inputs(self, batch: dict[str, torch.Tensor]) -> list[torch.Tensor]:
        """The network's inputs for a training batch (already ``window`` frames long)."""
        return [batch[k].float() for k in self.input_keys] + [batch["valid"].float()]

    # ---- Model interface --------------------------------------------------------------------
    def fit(self, train: Any, val: Any = None, seed: int = 0, progress: bool = False) -> TorchBaseline:
        """Train on ``train`` episodes with early stopping on ``val`` (see :mod:`baselines.training`)."""
        from baselines.training import train_model

        train_model(self, train, val, seed=seed, progress=progress)
        self.fitted = True
        self._compiled.clear()
        return self

    def predict_proba(self, batch: Batch) -> np.ndarray:
        """Probabilities (B, 3) for windows ending at the predicted frames."""
        inputs = self.numpy_inputs(batch)
        if inputs[0].shape[0] == 0:
            return np.zeros((0, 3), np.float32)
        if self.device == "gpu":
            return self._predict_torch(inputs, torch.device("cuda"))
        backend = self._backend
        if backend == "eager":
            return self._predict_torch(inputs, torch.device("cpu"))
        runner = self._compile(backend, torch.get_num_threads())
        return runner(inputs)

    def predict_frames(self, episodes: Any) -> np.ndarray | None:
        """Every present frame of ``episodes`` at once through the network's ``episode_proba``, if it has one.

        Networks that share per-frame work between overlapping windows (stgcnn, simlpe) define
        ``episode_proba(*inputs, valid, window)`` on whole-episode arrays (E, F, ...); it runs in eager
        PyTorch under ``inference_mode`` on the CPU, with torch's threads. The others (and the 'eager'
        backend and the GPU) return None: the runner then
        feeds windows to :meth:`predict_proba`.
        """
        episode_proba = getattr(self.net, "episode_proba", None)
        if episode_proba is None or self.device != "cpu" or self._backend == "eager":
            return None
        present = np.asarray(episodes.present, bool)
        arrays = [getattr(episodes, k) for k in self.input_keys]
        if any(a is None for a in arrays):
            raise ValueError(f"episodes were loaded without {', '.join(self.input_keys)}")
        inputs = [torch.from_numpy(np.ascontiguousarray(a, dtype=np.float32)) for a in arrays]
        with torch.inference_mode():
            out = episode_proba(*inputs, torch.from_numpy(present.astype(np.float32)), self.window)
        return out.numpy()

    def eager_reference(self):
        """Plain eager PyTorch (autograd on, no inference mode) on the same weights: the latency reference."""
        net = self.net

        def run(batch: Batch) -> np.ndarray:
            tensors = [torch.from_numpy(a) for a in self.numpy_inputs(batch)]
            return net(*tensors).detach().numpy()

        return run

    def set_backend(self, backend: str) -> TorchBaseline:
        """Choose the CPU inference path: 'onnx' (ONNX Runtime), 'jit' (TorchScript trace+freeze) or 'eager'."""
        BACKEND.check(backend, ValueError, caller=f"{type(self).__name__}.set_backend")
        self._backend = backend
        return self

    def to(self, device: str) -> TorchBaseline:
        """Run on 'cpu' or 'gpu' (CUDA, eager PyTorch in inference mode)."""
        if device == "gpu" and not torch.cuda.is_available():
            raise ValueError("no CUDA device is available")
        DEVICE.check(device, ValueError, caller=f"{type(self).__name__}.to")
        self.device = device
        self.net.to("cuda" if device == "gpu" else "cpu")
        return self

    @classmethod
    def default_weights_path(cls, version: str | None = None) -> Path:
        """The shipped weights folder of dataset ``version`` (default: the default version)."""
        return shipped_weights(cls.name, version)

    @classmethod
    def for_checks(cls) -> TorchBaseline:
        """A small training budget so the conformance checks fit in seconds."""
        return cls(max_epochs=1, samples_per_epoch=512, max_seconds=30.0, batch_size=128)

    def n_parameters(self) -> int:
        return int(sum(p.numel() for p in self.net.parameters() if p.requires_grad))

    def config(self) -> dict[str, Any]:
        return dict(self.cfg)

    # ---- inference back-ends ----------------------------------------------------------------
    def _predict_torch(self, inputs: list[np.ndarray], device: torch.device) -> np.ndarray:
        with torch.inference_mode():
            out = self.net(*[torch.from_numpy(a).to(device) for a in inputs])
        return out.float().cpu().numpy()

    def _example(self) -> list[torch.Tensor]:
        shapes = {"lidar": (2, self.window, 9), "skeleton": (2, self.window, 135)}
        return [torch.zeros(shapes[k]) for k in self.input_keys] + [torch.ones(2, self.window)]

    def _compile(self, backend: str, threads: int):
        key = (backend, threads)
        if key in self._compiled:
            return self._compiled[key]
        runner = None
        if backend == "onnx":
            runner = self._onnx_runner(threads)
            if runner is None:
                backend = "jit"
        if runner is None:
            with torch.no_grad(), warnings.catch_warnings():
                warnings.simplefilter("ignore")  # tracer warnings about shape checks that are constant here
                traced = torch.jit.freeze(torch.jit.trace(self.net.eval(), tuple(self._example())))

            def runner(inputs: list[np.ndarray], _m=traced) -> np.ndarray:
                with torch.inference_mode():
                    return _m(*[torch.from_numpy(a) for a in inputs]).numpy()

        self._compiled[key] = runner
        return runner

    def _onnx_runner(self, threads: int):
        try:
            import onnxruntime as ort
        except ImportError:
            return None
        names = [*self.input_keys, "valid"]
        buffer = io.BytesIO()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                torch.onnx.export(
                    self.net.eval(), tuple(self._example()), buffer, dynamo=False, input_names=names,
                    output_names=["proba"], dynamic_axes={n: {0: "batch"} for n in [*names, "proba"]},
                    opset_version=17,
                )
            except Exception as exc:  # the exporter needs the 'onnx' package; fall back to TorchScript
                warnings.warn(f"ONNX export of {self.name} failed ({exc}); using TorchScript", stacklevel=2)
                return None
        options = ort.SessionOptions()
        options.intra_op_num_threads = max(1, threads)
        options.inter_op_num_threads = 1
        options.log_severity_level = 3
        session = ort.InferenceSession(buffer.getvalue(), options, providers=["CPUExecutionProvider"])

        def runner(inputs: list[np.ndarray]) -> np.ndarray:
            return session.run(None, dict(zip(names, inputs, strict=True)))[0]

        return runner

    # ---- persistence ------------------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        """Write ``model.pt`` (weights, config, versions) and ``training.json`` into the folder ``path``."""
        folder = Path(path)
        folder.mkdir(parents=True, exist_ok=True)
        payload = {
            "format_version": FORMAT_VERSION, "name": self.name, "config": self.cfg,
            "state_dict": {k: v.detach().cpu() for k, v in self.net.state_dict().items()},
            "versions": {"torch": str(torch.__version__), "hint_bench": package_version(),
                         "python": platform.python_version()},
        }
        write_atomically(folder / "model.pt", lambda tmp: torch.save(payload, tmp))
        training = json.dumps(self.training_info, indent=2, sort_keys=True) + "\n"
        write_bytes_atomically(folder / "training.json", training)

    @classmethod
    def load(cls, path: str | Path) -> TorchBaseline:
        """Read a folder written by :meth:`save`; refuse another model's or an unknown format's file."""
        file = Path(path) / "model.pt"
        if not file.is_file():
            raise ModelLoadError(
                f"{file} is missing: expected the weights of model {cls.name!r} written by save(). "
                f"Train them with 'hint-eval train --models {cls.name}' (or restore baselines/weights/ from git)."
            )
        try:
            payload = torch.load(file, map_location="cpu", weights_only=True)
        except Exception as exc:
            reason = str(exc).strip().splitlines()[0][:200]
            raise ModelLoadError(f"{file} is not a readable {cls.name} weights file ({type(exc).__name__}: {reason}). "
                                 f"Retrain with 'hint-eval train --models {cls.name}'.") from None
        if payload.get("format_version") != FORMAT_VERSION or payload.get("name") != cls.name:
            raise ModelLoadError(
                f"{file} holds format {payload.get('format_version')!r} of model {payload.get('name')!r}; expected "
                f"format {FORMAT_VERSION} of {cls.name!r}. Retrain with 'hint-eval train --models {cls.name}'."
            )
        saved = {k: v for k, v in payload["config"].items() if k in cls.hyper_parameters()}
        # weights whose config names no window (the 1.0 and 2.0 ones) were trained with the class's
        model = cls(**{"window": cls.window, **saved})
        if "window" not in saved:
            model.cfg.pop("window")  # the config stays what the weights recorded
        model.net.load_state_dict(payload["state_dict"])
        model.net.eval()
        info = Path(path) / "training.json"
        model.training_info = json.loads(info.read_text(encoding="utf-8")) if info.is_file() else {}
        model.fitted = True
        return model

    @classmethod
    def pretrained(cls, version: str | None = None) -> TorchBaseline:
        """The weights shipped under ``baselines/weights/<version>/<name>/`` for dataset ``version``."""
        return cls.load(shipped_weights(cls.name, version))


