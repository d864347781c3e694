"""The release build's shortcut gate (docs/design.md section 11).

A version that declares ``"gate": true`` in ``schemas/versions.json`` (2.0, and every custom
build of it) is audited while it is built, after its tables are written and before its
manifest: the probes are fit on the training split and scored on the **validation** split's
trigger snapshots (so the world is never tuned on the test set) and on the test snapshots (for
the data card). The build refuses, naming the probe and its figure, when a shortcut probe
exceeds 50 % or the ceiling 92 % at the reference condition on the validation snapshots.

The gate needs a validation split big enough to mean something: with fewer than
:data:`MIN_VAL_PER_CLASS` validation episodes per class (``mini``, or ``2.0`` built with
``--episodes-per-class`` under 50) it is skipped and the manifest and data card say so.
``--no-gate`` skips it on purpose (a world under development); the audit still runs and its
figures go into the data card, marked as not enforced.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from generator.release.versions import Preset, split_of

MIN_VAL_PER_CLASS = 10


@dataclass(frozen=True)
class GatePlan:
    """Whether a build audits itself and whether the audit may refuse it."""

    audit: bool
    enforce: bool
    state: str  # what the manifest and data card say

    def identity(self) -> dict[str, str]:
        """The manifest field that tells a gated build from an ungated one (nothing when not audited)."""
        return {"audit_gate": self.state} if self.state else {}


def plan(p: Preset, gate: bool | None) -> GatePlan:
    """The gate of preset ``p``; ``gate`` True forces it, False skips it, None follows the version."""
    n_val = sum(split_of(k, p.train_per_class) == "val" for k in range(p.train_per_class))
    if gate is False:
        return GatePlan(True, False, "skipped (--no-gate)") if p.gate else GatePlan(False, False, "")
    if gate is True:
        return GatePlan(True, True, "enforced")
    if not p.gate:
        return GatePlan(False, False, "")
    if n_val < MIN_VAL_PER_CLASS:
        return GatePlan(False, False, f"skipped (too small: {n_val} validation episodes per class, the gate needs "
                                      f"{MIN_VAL_PER_CLASS})")
    return GatePlan(True, True, "enforced")


def audit_build(root: Path, gate: GatePlan, progress: bool) -> tuple[str, dict[str, Any], str | None]:
    """Audit the release being written in ``root``.

    Returns the data card's section, the manifest's ``audit`` entry and, when the gate refuses,
    the one-paragraph reason (the caller raises it before writing the manifest).
    """
    from generator.release.audit.folder import audit_folder, sample_note
    from generator.release.audit.probes import audit_markdown, gate_message

    if not gate.audit:
        note = f"## Shortcut audit\n\nNot run: gate {gate.state}.\n" if gate.state else ""
        return note, ({"gate": gate.state} if gate.state else {}), None
    if progress:
        print("auditing the release for shortcuts (validation and test snapshots) ...", file=sys.stderr)
    results = audit_folder(root, ("val", "test"))
    val, test = results["val"], results["test"]
    section = audit_markdown(results) + sample_note(root, ("val", "test")) + (
        f"\nGate: {gate.state}, on the validation snapshots.\n")
    entry = {"gate": gate.state, "passed": val["gate"]["passed"],
             **{split: {probe: r["probes"][probe]["reference"]["accuracy"] for probe in r["probes"]}
                for split, r in (("val", val), ("test", test))}}
    refusal = gate_message(val) if gate.enforce and not val["gate"]["passed"] else None
    if refusal and progress:
        print(section, file=sys.stderr)
    return section, entry, refusal
