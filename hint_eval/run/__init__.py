"""Running models: the runner that turns registered models into scored submissions, and its worker pool.

The public names below are imported on first use (:func:`schemas.kit.lazy.lazy_exports`).
``hint_eval.run.runner`` is the module; the run function is ``hint_eval.run.run``.
"""

from __future__ import annotations

from schemas.kit.lazy import lazy_exports

_LAZY: dict[str, str] = {
    "run": "hint_eval.run.runner:run",
    "RunOptions": "hint_eval.run.runner:RunOptions",
    "RunResult": "hint_eval.run.runner:RunResult",
}

__all__ = sorted(_LAZY)
__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
