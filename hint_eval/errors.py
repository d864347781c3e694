"""Errors raised by hint_eval. Every message says what was wrong, what was expected and the fix."""

from __future__ import annotations

from hint_data.errors import DataError


class EvalError(Exception):
    """Base class of every hint_eval error; the CLI prints it as one paragraph and exits 1."""


class UnknownModelError(EvalError, KeyError):
    """A model name that no installed plugin registers."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


HANDLED_ERRORS: tuple[type[BaseException], ...] = (EvalError, DataError)


class ReportError(EvalError):
    """A summary CSV or submissions folder that cannot be turned into a report or a leaderboard."""
