"""Errors raised by hint_eval. Every message says what was wrong, what was expected and the fix."""

from __future__ import annotations

from dataclasses import dataclass

from hint_data.errors import DataError


class EvalError(Exception):
    """Base class of every hint_eval error; the CLI prints it as one paragraph and exits 1."""


class UnknownModelError(EvalError, KeyError):
    """A model name that no installed plugin registers."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class ModelLoadError(EvalError):
    """A model whose plugin cannot be imported or whose weights are missing or unreadable."""


class ModelCheckError(EvalError):
    """A model that fails one of the ``hint-eval check-model`` conformance checks."""


HANDLED_ERRORS: tuple[type[BaseException], ...] = (EvalError, DataError)


class ReportError(EvalError):
    """A summary CSV or submissions folder that cannot be turned into a report or a leaderboard."""


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a submission: where it is, what was expected, what was found, the fix.

    ``line`` is the 1-based line a user sees in the CSV (the header is line 1, the first data row
    line 2); None for a problem of the whole file or a row that is missing. ``rule`` names the
    schema rule that was broken (``properties.<column>.<keyword>``, ``required``, ``x-hint.<rule>``).
    """

    line: int | None
    column: str | None
    expected: str
    found: str
    fix: str
    rule: str

    def __str__(self) -> str:
        where = f"line {self.line}" if self.line is not None else "file"
        if self.column:
            where += f", column {self.column}"
        return f"{where}: expected {self.expected}, found {self.found}. Fix: {self.fix}."


class SubmissionError(EvalError):
    """A submission (predictions file or meta.json) that breaks the submission schema; carries every Problem."""

    def __init__(self, source: str, problems: list[Problem], total: int | None = None, cap: int = 50,
                 counts: dict[str, int] | None = None) -> None:
        self.source = source
        self.problems = list(problems)
        self.total = len(self.problems) if total is None else total
        self.cap = cap
        self.counts = dict(counts or {})  # rule -> number of problems, all of them (not only those listed)
        super().__init__(self._render())

    def __reduce__(self) -> tuple:
        # rebuilt from its fields, not from the rendered message, so it crosses a process boundary (runner workers)
        return type(self), (self.source, self.problems, self.total, self.cap, self.counts)

    def _render(self) -> str:
        shown = self.problems[: self.cap]
        head = f"{self.source} is not a valid HINT-Bench submission: {self.total:,} problem(s)."
        lines = [head, *(f"  {p}" for p in shown)]
        if self.total > len(shown):
            lines.append(f"  ... and {self.total - len(shown):,} more.")
            if self.counts:
                tally = ", ".join(f"{rule} {n:,}" for rule, n in sorted(self.counts.items(), key=lambda kv: -kv[1]))
                lines.append(f"  Problems by rule: {tally}.")
        lines.append("Nothing was scored or written. 'hint-eval describe' shows the expected format.")
        return "\n".join(lines)


class ScoringError(EvalError):
    """A valid submission that cannot be scored against the named release (e.g. a public one without labels)."""
