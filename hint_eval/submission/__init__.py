"""Submissions: reading files, validating them against the test set, writing and describing them.

``validate`` checks against a full release (trigger-aware messages) or, with ``public=True``,
against the public facts only; ``validate_public`` is the latter and nothing else (the board's).

The public names below are imported on first use (:func:`schemas.kit.lazy.lazy_exports`).
``hint_eval.submission.describe`` is the module; the describe function is re-exported as ``describe_submission``.
"""

from __future__ import annotations

from schemas.kit.lazy import lazy_exports

_LAZY: dict[str, str] = {
    "validate": "hint_eval.submission.validation:validate",
    "validate_public": "hint_eval.submission.validation:validate_public",
    "size_limits": "hint_eval.submission.validation:size_limits",
    "SizeLimits": "hint_eval.submission.limits:SizeLimits",
    "ValidationReport": "hint_eval.submission.validation:ValidationReport",
    "Columns": "hint_eval.submission.validation:Columns",
    "check_rows": "hint_eval.submission.validation:check_rows",
    "write_submission": "hint_eval.submission.writer:write_submission",
    "read_predictions": "hint_eval.submission.reading:read_predictions",
    "read_meta": "hint_eval.submission.reading:read_meta",
    "find_meta": "hint_eval.submission.reading:find_meta",
    "row_schema": "hint_eval.submission.reading:row_schema",
    "meta_schema": "hint_eval.submission.reading:meta_schema",
    "schema_version": "hint_eval.submission.reading:schema_version",
    "SubmissionTable": "hint_eval.submission.reading:SubmissionTable",
    "META_NAME": "hint_eval.submission.reading:META_NAME",
    "SUFFIXES": "hint_eval.submission.reading:SUFFIXES",
    "describe_submission": "hint_eval.submission.describe:describe",
    "TestSet": "hint_eval.submission.testset:TestSet",
    "load_testset": "hint_eval.submission.testset:load_testset",
}

__all__ = sorted(_LAZY)
__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
