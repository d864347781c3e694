"""The audit's Markdown: the data card's section (and ``hint-data audit``'s AUDIT.md).

Two renderers. :func:`audit_markdown` writes the current section: every probe under its current
name, the commitment probe and the latent ceiling (or why they do not apply), the gate's limits
of the world. :func:`legacy_markdown` is 2.0's section, word for word and under 2.0's names (the
summary probe as ``ceiling``): the data card of a build of a pre-3.0 world keeps its bytes.
"""

from __future__ import annotations

from typing import Any

from generator.release.audit.commitment import COMMITMENT_FEATURES, LATENT_FEATURES
from generator.release.audit.document import limits_text
from generator.release.audit.features import PROBES
from generator.release.audit.profile import legacy_name

#: 2.0's probe descriptions and limits as its data card states them (frozen: the card keeps its bytes).
LEGACY_DESCRIPTIONS: dict[str, str] = {
    "presence": "person detected and track valid (shares over the window, at the trigger frame)",
    "position": "tracked x, y and the skeleton's lateral offset and depth at the trigger frame",
    "speed": "tracked speed (mean, std, min, max, at the trigger) and mean turn rate",
    "metadata": "only the snapshot's own trigger: its type, value and frame (when it fired)",
    "trigger_table": "the episode's whole trigger table (every spatial trigger frame, future ones too); "
                     "withheld from public exports, so reported, not gated",
    "ceiling": "window summaries: tracked motion, robot distance, presence, skeleton geometry, head and body cues",
}
LEGACY_LIMITS: dict[str, float] = {"shortcut": 0.50, "ceiling": 0.92}
DESCRIPTIONS: dict[str, str] = {**PROBES, "commitment": COMMITMENT_FEATURES, "latent_ceiling": LATENT_FEATURES}


def _pct(entry: dict[str, Any]) -> str:
    if entry["accuracy"] is None:
        return "n/a"
    return f"{100 * entry['accuracy']:.1f} [{100 * entry['low']:.1f}, {100 * entry['high']:.1f}]"


def _cell_header(cells: list[str]) -> str:
    return " | ".join(c.replace("spatial-", "").replace("temporal-", "") + ("m" if c.startswith("s") else "s")
                      for c in cells)


def _split_title(split: str, result: dict[str, Any]) -> str:
    gate = "passed" if result["gate"]["passed"] else "FAILED"
    return (f"{'Validation' if split == 'val' else 'Test'} snapshots ({result['scored_on']['snapshots']} snapshots "
            f"of {result['scored_on']['episodes']} episodes; gate {gate})")


def legacy_markdown(results: dict[str, dict[str, Any]], heading: str = "##") -> str:
    """2.0's audit section, word for word (one table per evaluated split, accuracy % [95 % CI])."""
    lines = [f"{heading} Shortcut audit", "",
             "Small probes (scikit-learn HistGradientBoosting, fixed settings) fit on the training split's trigger "
             "snapshots and scored on the snapshots named below; each sees one narrow view of the window that "
             "ends at the trigger frame, so a high score names a shortcut. Accuracy in % with 95 % clustered "
             "bootstrap intervals over episodes; chance is 33.3 %. Limits: every shortcut probe at most "
             f"{100 * LEGACY_LIMITS['shortcut']:.0f} % and the ceiling at most {100 * LEGACY_LIMITS['ceiling']:.0f} % "
             "at the reference condition (spatial 3 m + temporal 5 s, sigma 0). `trigger_table` is reported, not "
             "gated: it reads future triggers, and public exports withhold the trigger table.", ""]
    for probe, what in LEGACY_DESCRIPTIONS.items():
        lines.append(f"- `{probe}`: {what}")
    for split, result in results.items():
        cells = list(next(iter(result["probes"].values()))["triggers"])
        lines += ["", f"{heading}# {_split_title(split, result)}", ""]
        lines.append("| probe | reference | " + _cell_header(cells) + " |")
        lines.append("|---|---|" + "---|" * len(cells))
        for probe, entry in result["probes"].items():
            row = [_pct(entry["triggers"][c]) for c in cells]
            lines.append(f"| {legacy_name(probe)} | {_pct(entry['reference'])} | " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def _shares(entry: dict[str, Any], cells: list[str]) -> str:
    shares = entry.get("before_commitment") or {}
    return ", ".join(f"{_cell_header([c])} {100 * shares[c]:.0f} %" for c in cells if shares.get(c) is not None)


def audit_markdown(results: dict[str, dict[str, Any]], heading: str = "##") -> str:
    """The audit section: every probe per trigger and at the reference condition, per evaluated split."""
    first = next(iter(results.values()))
    limits = first["limits"]
    lines = [f"{heading} Audit: shortcuts, modalities, fingerprint and latent ceiling", "",
             "Probes (scikit-learn HistGradientBoosting, fixed settings) fit on the training split's trigger "
             "snapshots and scored on the snapshots named below. The shortcut probes each see one narrow view of "
             "the window that ends at the trigger frame, so a high score names a shortcut; the summary probe sees "
             "summaries of everything in it (2.0 called it the ceiling: it is no bound); the modality probes say "
             "where the information is (LiDAR, skeleton, both). The commitment probe reads ground-truth kinematics "
             "of windows that end before the episode commits, trained on ground-truth episodes the audit simulates "
             "itself: with one controller for every class it must stay near chance. The latent ceiling is the "
             "accuracy of a classifier that knows the simulator's latent variables up to the trigger, computed "
             "exactly (docs/dataset.md): no model of these sensors beats it on average. Accuracy in % with 95 % "
             "clustered bootstrap intervals over episodes; chance is 33.3 %. Gate (validation split, reference "
             f"condition: spatial 3 m + temporal 5 s, sigma 0): {limits_text(limits)}"
             + (" (the commitment probe over every window before commitment)" if "commitment" in limits else "")
             + ". `trigger_table` is reported, not gated: it reads future triggers, and public exports withhold "
             "the trigger table.", ""]
    for probe in first["probes"]:
        lines.append(f"- `{probe}`: {DESCRIPTIONS[probe]}")
    for split, result in results.items():
        probes = result["probes"]
        cells = list(next(iter(probes.values()))["triggers"])
        lines += ["", f"{heading}# {_split_title(split, result)}", "",
                  "| probe | reference | " + _cell_header(cells) + " |", "|---|---|" + "---|" * len(cells)]
        for probe, entry in probes.items():
            row = [_pct(entry["triggers"][c]) for c in cells]
            label = f"{probe} (before commitment)" if probe == "commitment" else probe
            lines.append(f"| {label} | {_pct(entry['reference'])} | " + " | ".join(row) + " |")
        lines.append("")
        commitment, latent = probes.get("commitment"), probes.get("latent_ceiling")
        if commitment is not None and commitment["applicable"]:
            lines.append(f"Commitment probe over every window before commitment: {_pct(commitment['all'])} "
                         f"({commitment['all']['n']} windows; fit on {commitment['fit_on']['windows']} windows of "
                         f"{commitment['fit_on']['episodes']} simulated ground-truth episodes). Snapshots before "
                         f"commitment: {_shares(commitment, cells)}.")
        elif commitment is not None:
            lines.append(f"Commitment probe: not applicable ({commitment['reason']}).")
        if latent is not None and not latent["applicable"]:
            lines.append(f"Latent ceiling: not applicable ({latent['reason']}).")
    return "\n".join(lines) + "\n"
