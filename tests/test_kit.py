"""The shared helpers of schemas/kit (used by generator, hint_data and hint_eval alike)."""

from __future__ import annotations

from schemas.kit.suggest import did_you_mean


def test_did_you_mean_names_the_closest_choice_or_nothing():
    assert did_you_mean("colaborative", ["adversarial", "collaborative", "neutral"]) == " Did you mean 'collaborative'?"
    assert did_you_mean("xyz", ["adversarial", "collaborative", "neutral"]) == ""
    assert did_you_mean(1.1, [1.0, "mini"], cutoff=0.4) == " Did you mean '1.0'?"
