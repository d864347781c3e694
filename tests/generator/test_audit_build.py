"""What a build of a world after 2.0 writes of its audit: audit.json in the release folder, the new names.

(A pre-3.0 world's build writes 2.0's files: tests/generator/test_release_gate.py.)
"""

from __future__ import annotations

import dataclasses
import json

from generator.config import load_world
from generator.release import ReleaseOptions, build_release
from generator.release.audit.profile import LIMITS_3_0, AuditWorld
from generator.release.build import writer as writer_mod
from generator.release.build.scripted import scripted_episodes
from generator.release.versions import preset

PER_CLASS = 10


def test_a_later_world_writes_audit_json_under_the_new_names(tmp_path, monkeypatch):
    """A world after 2.0 (here: 2.0's config under another name, no commitment time) gets 3.0's audit."""
    later = AuditWorld(name="2.9", limits=LIMITS_3_0, legacy=False, config=load_world("2.0"))
    monkeypatch.setattr(writer_mod, "audit_world", lambda *a, **k: later)
    monkeypatch.setattr(writer_mod, "preset", lambda *a, **k: dataclasses.replace(preset("mini", PER_CLASS), gate=True))
    root = build_release("mini", tmp_path, ReleaseOptions(recorder=scripted_episodes, progress=False, workers=1,
                                                          episodes_per_class=PER_CLASS, gate=False))
    manifest = json.loads((root / "manifest.json").read_text())
    assert "audit.json" in {f["path"] for f in manifest["files"]}
    document = json.loads((root / "audit.json").read_text())
    assert document["version"] == "mini" and set(document) >= {"val", "test"}
    for split in ("val", "test"):
        probes = document[split]["probes"]
        assert {"summary", "lidar", "skeleton", "both", "commitment", "latent_ceiling"} <= set(probes)
        assert "ceiling" not in probes and document[split]["limits"]["presence"] == 0.45
        assert not probes["latent_ceiling"]["applicable"] and "commitment time" in probes["latent_ceiling"]["reason"]
        assert {p: e for p, e in manifest["audit"][split].items()} == {
            p: (None if not e.get("applicable", True) else e["reference"]["accuracy"]) for p, e in probes.items()}
    card = (root / "DATACARD.md").read_text()
    assert "| summary |" in card and "| ceiling |" not in card and "Latent ceiling: not applicable" in card
    # the leaderboard's reader finds the audit and says there is no ceiling to measure headroom against
    from hint_eval.report.ceiling import release_audit

    figures = release_audit(root)
    assert not figures.has_ceiling and "latent_ceiling" in figures.missing and "summary" in figures.probes

