"""Argument checks for the public functions, with one message grammar (scikit-learn's).

"The 'split' parameter of load_train must be one of 'train', 'val', 'test'. Got 'tran' instead."
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import schemas
from hint_data.errors import InvalidParameterError

LAYOUT: dict[str, Any] = schemas.layout()  # not hint_data.release: keep the CLI's --help free of pandas
NOISE_LEVELS: tuple[float, ...] = tuple(LAYOUT["noise_levels"])

MODALITIES: tuple[str, ...] = ("lidar", "skeleton", "both")
SPLITS: tuple[str, ...] = tuple(LAYOUT["splits"])
TRIGGER_TYPES: tuple[str, ...] = tuple(LAYOUT["triggers"])
SOURCES: tuple[str, ...] = ("auto", "download", "regenerate")


def _fail(name: str, caller: str, allowed: str, value: Any) -> InvalidParameterError:
    return InvalidParameterError(f"The {name!r} parameter of {caller} must be {allowed}. Got {value!r} instead.")


def check_choice(value: Any, name: str, caller: str, choices: Sequence[Any], *, optional: bool = False) -> Any:
    """Return ``value`` when it is one of ``choices`` (or None when ``optional``), else raise."""
    if value is None and optional:
        return None
    if isinstance(value, str | int | float) and value in choices and type(value) is not bool:
        return value
    allowed = "one of " + ", ".join(repr(c) for c in choices) + (" or None" if optional else "")
    raise _fail(name, caller, allowed, value)


def check_noise(value: Any, caller: str, name: str = "noise") -> float:
    """Return the released noise level equal to ``value`` (within 1e-9), else raise."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        for level in NOISE_LEVELS:
            if abs(float(value) - level) < 1e-9:
                return level
    raise _fail(name, caller, "one of " + ", ".join(repr(level) for level in NOISE_LEVELS), value)


def check_trigger_value(trigger_type: str | None, value: Any, caller: str) -> int | None:
    """Return ``value`` when it is a released threshold of ``trigger_type`` (None passes), else raise."""
    if value is None:
        return None
    allowed: list[int] = sorted(
        {v for t, vals in LAYOUT["triggers"].items() if trigger_type in (None, t) for v in vals}
    )
    return check_choice(value, "trigger_value", caller, allowed, optional=True)
