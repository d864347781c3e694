"""Argument checks with one wording: scikit-learn's, with the house's fix at the end.

    The 'workers' parameter of build_release must be an integer >= 1. Got 0 instead. Leave --workers
    out to use one process per core.

A function declares the constraints of its arguments as data next to it: a module-level
:class:`Param` (the name, a constraint such as :class:`Interval` or :class:`OneOf`, the fix) that
the function calls :meth:`Param.check` on, naming its own package's error class. :func:`must_be`
builds the message for the few checks whose bound is known only at the call (a frame of one
episode). Every :class:`Param` is recorded in :func:`declared`, and one test
(tests/schemas/test_params.py) feeds each a value its constraint refuses and checks the message.
"""

from __future__ import annotations

import math
import numbers
import os
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from schemas.kit.suggest import did_you_mean

_SHOWN = 120  # characters of a refused value's repr shown in a message


def must_be(name: str, caller: str, expected: str, value: Any, fix: str = "") -> str:
    """The one wording: "The {name!r} parameter of {caller} must be {expected}. Got {value!r} instead. {fix}"."""
    shown = repr(value)
    if len(shown) > _SHOWN:
        shown = shown[: _SHOWN - 4] + " ..."
    text = f"The {name!r} parameter of {caller} must be {expected}. Got {shown} instead."
    return f"{text} {fix}" if fix else text


class Constraint:
    """What a declared argument must be: ``str(c)`` says it ("an integer >= 1"), ``accepts`` checks it.

    ``refused`` is a value the constraint refuses (the per-constraint test feeds it).
    """

    def accepts(self, value: Any) -> bool:
        raise NotImplementedError

    def normalize(self, value: Any) -> Any:
        """The value the function goes on with (the same one unless a subclass says otherwise)."""
        return value

    def hint(self, value: Any) -> str:
        """A sentence put before the declared fix ("Did you mean 'x'?"), or ""."""
        return ""

    @property
    def refused(self) -> Any:
        raise NotImplementedError


def _number(bound: float | None) -> str:
    """A bound as written: ``1``, ``0.5``, ``4294967295`` ("" for an open side)."""
    if bound is None:
        return ""
    return str(int(bound)) if float(bound).is_integer() else repr(float(bound))


def _is_int(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(float(value))


@dataclass(frozen=True)
class Interval(Constraint):
    """An integer (``kind=int``) or a finite number (``kind=float``) in ``[low, high]``; None leaves a side open."""

    kind: type = int
    low: float | None = None
    high: float | None = None

    def accepts(self, value: Any) -> bool:
        if not (_is_int(value) if self.kind is int else _is_real(value)):
            return False
        return (self.low is None or value >= self.low) and (self.high is None or value <= self.high)

    def normalize(self, value: Any) -> Any:
        return self.kind(value)

    def __str__(self) -> str:
        noun = "an integer" if self.kind is int else "a number"
        low, high = _number(self.low), _number(self.high)
        if low and high:
            return f"{noun} in [{low}, {high}]"
        if low:
            return f"{noun} >= {low}"
        return f"{noun} <= {high}" if high else noun

    @property
    def refused(self) -> Any:
        step = 1 if self.kind is int else 0.5
        if self.low is not None:
            return self.kind(self.low - step)
        return self.kind(self.high + step) if self.high is not None else "x"


@dataclass(frozen=True)
class OneOf(Constraint):
    """One of ``options`` (strings or numbers; a bool is never a number here); a near miss gets "did you mean"."""

    options: tuple[Any, ...]

    def accepts(self, value: Any) -> bool:
        return isinstance(value, str | int | float) and not isinstance(value, bool) and value in self.options

    def hint(self, value: Any) -> str:
        return did_you_mean(value, self.options) if isinstance(value, str) else ""

    def __str__(self) -> str:
        return "one of " + ", ".join(repr(o) for o in self.options)

    @property
    def refused(self) -> Any:
        return "not-an-option"


@dataclass(frozen=True)
class Near(Constraint):
    """A number within ``tolerance`` of one of ``levels``; the function goes on with that level."""

    levels: tuple[float, ...]
    tolerance: float = 1e-9

    def _level(self, value: Any) -> float | None:
        if _is_real(value):
            return next((lv for lv in self.levels if abs(float(value) - lv) < self.tolerance), None)
        return None

    def accepts(self, value: Any) -> bool:
        return self._level(value) is not None

    def normalize(self, value: Any) -> Any:
        return self._level(value)

    def __str__(self) -> str:
        return "one of " + ", ".join(repr(level) for level in self.levels)

    @property
    def refused(self) -> Any:
        return max(self.levels) + 1.0


@dataclass(frozen=True)
class SomeOf(Constraint):
    """A non-empty list of values, each one of ``options``; the function goes on with a list."""

    options: tuple[Any, ...]

    def accepts(self, value: Any) -> bool:
        if isinstance(value, str | bytes) or not isinstance(value, Iterable):
            return False
        items = list(value)
        return bool(items) and all(OneOf(self.options).accepts(v) for v in items)

    def normalize(self, value: Any) -> Any:
        return list(value)

    def __str__(self) -> str:
        return "a non-empty list of " + ", ".join(repr(o) for o in self.options)

    @property
    def refused(self) -> Any:
        return ["not-an-option"]


@dataclass(frozen=True)
class Matches(Constraint):
    """A string matching the regular expression ``pattern``; ``what`` says it in words."""

    pattern: str
    what: str

    def accepts(self, value: Any) -> bool:
        return isinstance(value, str) and re.fullmatch(self.pattern, value) is not None

    def __str__(self) -> str:
        return self.what

    @property
    def refused(self) -> Any:
        return "!"


@dataclass(frozen=True)
class EndsWith(Constraint):
    """A path (string or os.PathLike) whose name ends with one of ``suffixes`` (case-insensitive)."""

    suffixes: tuple[str, ...]

    def accepts(self, value: Any) -> bool:
        if not isinstance(value, str | os.PathLike):
            return False
        return str(os.fspath(value)).lower().endswith(tuple(s.lower() for s in self.suffixes))

    def __str__(self) -> str:
        return "a path ending in " + " or ".join(self.suffixes)

    @property
    def refused(self) -> Any:
        return "out.txt"


@dataclass(frozen=True)
class Satisfies(Constraint):
    """Any rule a function can test: ``test(value)`` is true, ``what`` says the rule, ``example`` breaks it."""

    test: Callable[[Any], bool]
    what: str
    example: Any

    def accepts(self, value: Any) -> bool:
        try:
            return bool(self.test(value))
        except (TypeError, ValueError):
            return False

    def __str__(self) -> str:
        return self.what

    @property
    def refused(self) -> Any:
        return self.example


_DECLARED: list[Param] = []


@dataclass(frozen=True)
class Param:
    """The declared constraint of one argument: its name, what it must be, the fix, and who checks it.

    ``caller`` is the function's name in the message (a shared declaration, such as the noise
    level, leaves it empty and each checker passes its own). ``optional`` admits None as well.
    """

    name: str
    constraint: Constraint
    fix: str = ""
    caller: str = ""
    optional: bool = False

    def __post_init__(self) -> None:
        _DECLARED.append(self)

    def expected(self) -> str:
        """What the argument must be, in words."""
        return f"{self.constraint} or None" if self.optional else str(self.constraint)

    def message(self, value: Any, caller: str | None = None, name: str | None = None) -> str:
        """The error message for ``value`` (:func:`must_be` with this declaration)."""
        fix = " ".join(part for part in (self.constraint.hint(value).strip(), self.fix) if part)  # hint first
        return must_be(name or self.name, caller or self.caller or "this function", self.expected(), value, fix)

    def check(self, value: Any, error: type[Exception], caller: str | None = None, name: str | None = None) -> Any:
        """``value`` (normalized: an int, the released level, a list) when it is allowed, else raise ``error``."""
        if value is None and self.optional:
            return None
        if self.constraint.accepts(value):
            return self.constraint.normalize(value)
        raise error(self.message(value, caller, name))


def declared() -> tuple[Param, ...]:
    """Every :class:`Param` declared so far (in the modules imported in this process)."""
    return tuple(_DECLARED)
