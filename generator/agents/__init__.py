"""The three SAC behaviour agents: training, shipped policies, evaluation and plots.

:func:`load_policies` returns the shipped policies (``generator/agents/policies/``) that the
recorder drives episodes with; nothing downstream retrains.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from generator.episodes import INTENTS
from generator.policy_io import POLICY_DIR, load_policy


def load_policies(intents: list[str] | tuple[str, ...] = INTENTS,
                  directory: str | Path | None = None) -> dict[str, Any]:
    """Load the SAC policy of each of ``intents`` from ``directory`` (default: the shipped ones)."""
    from generator.episodes import check_intent

    for intent in intents:
        check_intent(intent)
    return {intent: load_policy(intent, directory) for intent in intents}


__all__ = ["POLICY_DIR", "load_policies", "load_policy"]
