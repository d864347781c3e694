"""HINT-Bench evaluation: model plugins, submissions, metrics, scoring, runner, leaderboard."""

from schemas.kit.lazy import lazy_exports

# Public API, imported on first use so that ``import hint_eval`` stays light.
# name -> "module:attribute"; each area adds its entries here.
_LAZY: dict[str, str] = {
    "__version__": "schemas.kit.version:__version__",  # from the package metadata
    "validate": "hint_eval.submission.validation:validate",
    "score": "hint_eval.scoring.score:score",
    "write_submission": "hint_eval.submission.writer:write_submission",
    "Results": "hint_eval.scoring.results:Results",
    "ValidationReport": "hint_eval.submission.validation:ValidationReport",
}

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
