"""Errors of the board commands; each says what was wrong, what was expected and the fix."""

from __future__ import annotations

from hint_eval.errors import EvalError


class BoardError(EvalError):
    """A board command that cannot do its job (bad database URL, unknown team, unreachable server...)."""


def missing_extra(exc: ImportError) -> BoardError:
    """The error for a board dependency that is not installed."""
    return BoardError(
        f"the board needs the optional dependencies of hint-bench's 'board' extra ({exc.name or exc} is not "
        "installed). Install them with: pip install 'hint-bench[board]' (or 'make test', which installs them)."
    )
