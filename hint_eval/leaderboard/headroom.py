"""Each entry's headroom to the release audit's latent ceiling, as the leaderboard's outputs show it.

The board ranks by the early-recognition score (the mean of the spatial and temporal accuracy
AUC at sigma 0); an entry's headroom is the ceiling's early-recognition score minus the entry's,
in percentage points (:func:`hint_eval.report.ceiling.ceiling_early_score`, interval as in
:func:`hint_eval.report.ceiling.headroom`). The per-trigger table is the report's
(``report/table_headroom.md``). Shared by the Markdown, the CSV and the page, below all three.
"""

from __future__ import annotations

from hint_eval.leaderboard.ranking import Leaderboard, Standing
from hint_eval.report.ceiling import ceiling_early_score, headroom
from hint_eval.report.data import Estimate


def entry_headroom(board: Leaderboard, standing: Standing) -> Estimate | None:
    """The ceiling's early-recognition score minus the entry's; None without a ceiling or an entry score."""
    return headroom(ceiling_early_score(board.audit), standing.scores.get("early_score"))


def headroom_sentence(board: Leaderboard) -> str:
    """What the board says about the ceiling: its early-recognition score and source, or that there is none."""
    ceiling = ceiling_early_score(board.audit)
    if ceiling is None:
        why = board.audit.why_no_ceiling()
        return f"{why[0].upper()}{why[1:]}: no headroom is shown."
    interval = f" [{100 * ceiling.ci_low:.1f}, {100 * ceiling.ci_high:.1f}]" if ceiling.has_interval else ""
    return (f"Latent ceiling of this release (the accuracy of a classifier that knows the simulator's latent "
            f"variables up to the trigger; audit: {board.audit.source}): early-recognition score "
            f"{100 * ceiling.value:.1f} %{interval}. Headroom = the ceiling's score minus the entry's, in percentage "
            "points; its interval is conservative (ceiling low minus entry high to ceiling high minus entry low). "
            "Per trigger: report/table_headroom.md.")


def format_headroom(est: Estimate | None) -> str:
    """``"4.2 [1.0, 7.5]"`` (percentage points) or ``"n/a"``."""
    if est is None:
        return "n/a"
    text = f"{100 * est.value:.1f}"
    if est.has_interval:
        text += f" [{100 * est.ci_low:.1f}, {100 * est.ci_high:.1f}]"  # type: ignore[operator]
    return text
