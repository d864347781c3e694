"""Models: the plugin registry, the model checks, training and timing models
(running them is :mod:`hint_eval.run`).

The public names below are imported on first use (:func:`schemas.kit.lazy.lazy_exports`).
"""

from __future__ import annotations

from schemas.kit.lazy import lazy_exports

_LAZY: dict[str, str] = {
    "available": "hint_eval.models.registry:available",
    "register": "hint_eval.models.registry:register",
    "unregister": "hint_eval.models.registry:unregister",
    "canonical_name": "hint_eval.models.registry:canonical_name",
    "model_class": "hint_eval.models.registry:model_class",
    "create": "hint_eval.models.registry:create",
    "call_with_version": "hint_eval.models.registry:call_with_version",
    "run_checks": "hint_eval.models.checks:run_checks",
    "make_context": "hint_eval.models.checks:make_context",
    "CheckResult": "hint_eval.models.checks:CheckResult",
    "train_models": "hint_eval.models.train:train_models",
    "measure": "hint_eval.models.latency:measure",
    "Latency": "hint_eval.models.latency:Latency",
    "hardware": "hint_eval.models.latency:hardware",
}

__all__ = sorted(_LAZY)
__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
