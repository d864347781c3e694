"""The release build's shortcut gate: it refuses a leaky build and writes no manifest (scripted ``mini``)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re

import pytest

from generator.errors import ReleaseError
from generator.release import ReleaseOptions, build_release
from generator.release.audit.document import read_manifest_audit
from generator.release.audit.gate import MIN_VAL_PER_CLASS, plan
from generator.release.build import writer as writer_mod
from generator.release.build.scripted import scripted_episodes
from generator.release.versions import preset

PER_CLASS = 10  # 2 validation episodes per class: enough for the scripted classes to give themselves away


def test_the_gate_refuses_a_leaky_build_and_writes_no_manifest(tmp_path):
    with pytest.raises(ReleaseError) as err:
        build_release("mini", tmp_path, ReleaseOptions(recorder=scripted_episodes, progress=False, workers=1,
                                                       episodes_per_class=PER_CLASS, gate=True))
    text = str(err.value)
    assert "shortcut audit" in text and "validation split" in text and "No manifest was written" in text
    named = re.findall(r"(presence|position|speed|metadata|summary) probe (\d+\.\d) % > (50|92) %", text)
    assert named and all(float(acc) > float(limit) for _, acc, limit in named)
    assert list(tmp_path.iterdir()) == []  # neither the release nor its partial folder


def test_the_cli_reports_the_refusal_in_one_paragraph(tmp_path, monkeypatch, capsys):
    import sys

    from generator.cli import main

    build = writer_mod.build_release  # the command builds its own options: put the scripted recorder into them
    monkeypatch.setattr(writer_mod, "build_release", lambda version, out, options: build(
        version, out, dataclasses.replace(options, recorder=scripted_episodes)))
    monkeypatch.setattr(sys, "argv", ["hint-gen", "dataset", "--version", "mini", "--out", str(tmp_path),
                                      "--episodes-per-class", str(PER_CLASS), "--workers", "1", "--gate", "--quiet"])
    with pytest.raises(SystemExit) as done:
        main()
    err = capsys.readouterr().err
    assert done.value.code == 1 and "Traceback" not in err
    assert err.startswith("Error: the release failed its shortcut audit") and err.count("\n") == 1
    assert not list(tmp_path.glob("*/manifest.json"))


def test_an_ungated_build_carries_the_audit_and_hint_data_audit_reproduces_it(tmp_path, monkeypatch):
    """--no-gate on a version that declares the gate: built, and its card and manifest say what the audit found."""
    from hint_data.audit import audit_release

    gated = dataclasses.replace(preset("mini", PER_CLASS), gate=True)
    monkeypatch.setattr(writer_mod, "preset", lambda *a, **k: gated)
    root = build_release("mini", tmp_path, ReleaseOptions(recorder=scripted_episodes, progress=False, workers=1,
                                                          episodes_per_class=PER_CLASS, gate=False))
    manifest = json.loads((root / "manifest.json").read_text())
    assert manifest["audit_gate"] == manifest["audit"]["gate"] == "skipped (--no-gate)"
    assert manifest["audit"]["passed"] is False  # the scripted classes are a shortcut, said, not hidden
    card = (root / "DATACARD.md").read_text()
    assert "## Shortcut audit" in card and "### Validation snapshots" in card and "### Test snapshots" in card
    assert not (root / "audit.json").exists()  # a pre-3.0 world's release holds the files it held
    # the rename of the ceiling to the summary probe keeps a pre-3.0 build's bytes: this build's audit section and
    # manifest entry are, byte for byte, those of the same build made before it (main at c3fea91)
    section = card[card.index("## Shortcut audit"):].encode()
    assert hashlib.sha256(section).hexdigest() == "1be0e63125dbcb5b45326408412e4177125c8127402db616779a5720bcf37db0"
    entry = json.dumps(manifest["audit"], sort_keys=True).encode()
    assert hashlib.sha256(entry).hexdigest() == "20adc18cb09057a1ab82daace51351b12cc30dae9a19e621e8b51be22f55650b"
    # a pre-3.0 world's build writes 2.0's probes under 2.0's names (its bytes stay 2.0's); read under the new ones,
    # they are what hint-data audit finds, which runs the modality probes too
    assert set(manifest["audit"]["val"]) == {"presence", "position", "speed", "metadata", "trigger_table", "ceiling"}
    written = read_manifest_audit(manifest["audit"])
    for split in ("val", "test"):
        audited = audit_release(root, split=split)
        assert {p: audited["probes"][p]["reference"]["accuracy"] for p in written[split]} == written[split]
        assert {"lidar", "skeleton", "both"} <= set(audited["probes"])


def test_which_builds_are_gated():
    assert plan(preset("2.0"), None).enforce and plan(preset("2.0"), None).identity() == {"audit_gate": "enforced"}
    assert not plan(preset("1.0"), None).audit and plan(preset("1.0"), None).identity() == {}  # 1.0 keeps its bytes
    assert not plan(preset("mini"), None).audit  # too small to mean anything, and not declared
    small = plan(preset("2.0", episodes_per_class=5 * MIN_VAL_PER_CLASS - 5), None)
    assert not small.audit and small.state.startswith("skipped (too small")
    assert plan(preset("2.0", episodes_per_class=5 * MIN_VAL_PER_CLASS), None).enforce
    skipped = plan(preset("2.0"), False)
    assert skipped.audit and not skipped.enforce and skipped.state == "skipped (--no-gate)"
    assert plan(preset("mini"), True).enforce
