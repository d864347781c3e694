"""HINT-Bench evaluation: model plugins, submissions, metrics, scoring, runner, leaderboard."""

__version__ = "0.1.0"

# Public API, imported on first use so that ``import hint_eval`` stays light.
# name -> "module:attribute"; each area adds its entries here.
_LAZY: dict[str, str] = {
    "validate": "hint_eval.submission.validation:validate",
    "score": "hint_eval.scoring.score:score",
    "write_submission": "hint_eval.submission.writer:write_submission",
    "Results": "hint_eval.scoring.results:Results",
    "ValidationReport": "hint_eval.submission.validation:ValidationReport",
}


def __getattr__(name: str):
    """Import a public API entry of ``_LAZY`` on first access."""
    if name in _LAZY:
        import importlib

        module, attribute = _LAZY[name].split(":")
        return getattr(importlib.import_module(module), attribute)
    raise AttributeError(f"module 'hint_eval' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY])
