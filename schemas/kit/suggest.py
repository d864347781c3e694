"""The "did you mean" hint of the project's error messages, written once for every package."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def did_you_mean(word: object, choices: Iterable[object], cutoff: float = 0.6) -> str:
    """``" Did you mean 'x'?"`` for the choice closest to ``word``, or ``""`` when none is close.

    The leading space lets callers write ``f"unknown thing {word!r}.{did_you_mean(word, known)} ..."``.
    ``cutoff`` is :func:`difflib.get_close_matches`'s similarity threshold (0 to 1).
    """
    close = difflib.get_close_matches(str(word), [str(c) for c in choices], n=1, cutoff=cutoff)
    return f" Did you mean {close[0]!r}?" if close else ""
