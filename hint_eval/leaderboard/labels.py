"""Labels shared by every leaderboard output (Markdown, CSV and the HTML page): rank and stamp text.

They sit below :mod:`hint_eval.leaderboard.output` and :mod:`hint_eval.leaderboard.html`, so
that neither of those imports the other.
"""

from __future__ import annotations

from hint_eval.leaderboard.ranking import Leaderboard, Standing


def rank_label(standing: Standing) -> str:
    """``"1"``, ``"=2"`` for a shared rank, ``"–"`` for an unranked entry."""
    if standing.rank is None:
        return "–"
    return f"={standing.rank}" if standing.shared else str(standing.rank)


def stamp_text(board: Leaderboard) -> str:
    """``key value`` pairs of the board's stamp, for the Markdown header and the page footer."""
    return ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in board.stamp.items() if v)
