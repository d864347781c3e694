"""The shortcut audit (``hint-data audit``) on fake releases: a leaky one is flagged, a clean one passes."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from hint_data.audit import audit_release
from hint_data.cli import cli
from hint_data.errors import DataError
from hint_data.synthetic import make_release

SIZE = {"train_per_class": 20, "test_per_class": 12, "frames": 100}


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    return make_release(tmp_path_factory.mktemp("clean"), version="clean", behaviour="identical", **SIZE)


@pytest.fixture(scope="module")
def presence_leak(tmp_path_factory):
    return make_release(tmp_path_factory.mktemp("leak"), version="leak", behaviour="presence", **SIZE)


@pytest.fixture(scope="module")
def distinct(tmp_path_factory):
    return make_release(tmp_path_factory.mktemp("distinct"), version="distinct", **SIZE)


def test_a_clean_release_passes_every_probe_near_chance(clean):
    result = audit_release(clean, resamples=200)
    assert result["gate"]["passed"], result["gate"]
    fitted = {p: e for p, e in result["probes"].items() if e.get("applicable", True)}
    for probe, entry in fitted.items():
        ref = entry["reference"]
        assert ref["n"] > 0 and ref["accuracy"] <= 0.5, (probe, ref)
        assert ref["low"] <= ref["accuracy"] <= ref["high"]
    assert set(fitted) == {"presence", "position", "speed", "metadata", "trigger_table", "summary", "lidar",
                           "skeleton", "both"}
    for probe in ("commitment", "latent_ceiling"):  # the fake world has no commitment time
        entry = result["probes"][probe]
        assert not entry["applicable"] and "commitment time" in entry["reason"] and entry["reference"]["n"] == 0
    assert set(next(iter(result["probes"].values()))["triggers"]) == {
        *(f"spatial-{r}" for r in (1, 2, 3, 4, 5)), *(f"temporal-{t}" for t in (1, 3, 5, 7, 9))}


def test_a_presence_leak_is_flagged_and_named(presence_leak):
    result = audit_release(presence_leak, resamples=200)
    failed = {f["probe"]: f for f in result["gate"]["failures"]}
    assert "presence" in failed and failed["presence"]["accuracy"] > 0.5 and failed["presence"]["limit"] == 0.5
    # speed and position are unknown without a track, so they see the leak too, but less of it
    assert failed["presence"]["accuracy"] == max(f["accuracy"] for f in failed.values())
    assert failed["presence"]["accuracy"] == pytest.approx(2 / 3, abs=0.1)  # adversarial found, the rest a toss


def test_behaviour_the_fakes_give_away_is_caught_on_the_val_split(distinct):
    result = audit_release(distinct, split="val", resamples=0)
    assert result["split"] == "val" and result["scored_on"]["triggers"] == "tracked-state trigger rule"
    failed = {f["probe"] for f in result["gate"]["failures"]}
    assert "position" in failed  # the fakes' classes head for different places
    assert result["probes"]["summary"]["reference"]["accuracy"] > 0.6


def test_the_same_release_gives_the_same_figures(clean):
    assert audit_release(clean, resamples=50) == audit_release(clean, resamples=50)


def test_probes_fit_in_two_processes_give_the_figures_of_one(distinct):
    from generator.release.audit.folder import audit_folder

    one = audit_folder(distinct, ("val", "test"), resamples=50, workers=1)
    two = audit_folder(distinct, ("val", "test"), resamples=50, workers=2)
    assert one == two
    assert one["val"]["probes"]["summary"]["reference"]["accuracy"] > 0.6  # real fits, not empty documents


@pytest.mark.parametrize("platform", ["darwin", "win32"])
def test_probes_fit_here_where_fork_is_unsafe(monkeypatch, platform):
    from generator.release.audit.probes import probe_pool

    monkeypatch.setattr(sys, "platform", platform)
    # no pool: the fits run in the calling process, the path of workers=1 (same figures, see the test above)
    assert probe_pool(2) is None


def test_probes_fork_on_linux(monkeypatch):
    from generator.release.audit.probes import probe_pool

    monkeypatch.setattr(sys, "platform", "linux")
    pool = probe_pool(2)
    try:
        assert pool is not None and pool._mp_context.get_start_method() == "fork"
    finally:
        pool.shutdown()


def test_cli_writes_audit_json_and_card_and_exits_3_on_a_shortcut(presence_leak, clean, tmp_path):
    runner = CliRunner()
    result = runner.invoke(cli, ["audit", str(presence_leak), "--out", str(tmp_path / "a"), "--resamples", "50"])
    assert result.exit_code == 3, result.output
    assert "presence" in result.output and "Shortcut found" in result.output
    doc = json.loads((tmp_path / "a" / "audit.json").read_text())
    assert doc["version"] == "leak" and not doc["gate"]["passed"]
    card = (tmp_path / "a" / "AUDIT.md").read_text()
    assert "| presence |" in card and "gate FAILED" in card
    ok = runner.invoke(cli, ["audit", str(clean), "--out", str(tmp_path / "b"), "--resamples", "50", "--json"])
    assert ok.exit_code == 0, ok.output
    assert json.loads(ok.output[: ok.output.rindex("}") + 1])["gate"]["passed"]


def test_an_unlabelled_release_is_refused_without_traceback(clean, tmp_path):
    from hint_data.public import export_public

    public = export_public(clean, tmp_path / "public")
    with pytest.raises(DataError, match="public export"):
        audit_release(public)
    result = CliRunner().invoke(cli, ["audit", str(public)])
    assert result.exit_code == 1 and "Traceback" not in result.output and "public export" in result.output


def test_val_snapshots_follow_the_tracked_trigger_rule():
    from generator.release.audit.features import AuditEpisodes, tracked_snapshots

    lidar = np.zeros((1, 100, 9), np.float32)
    lidar[0, :, 0:2] = (3.0, 2.0)
    lidar[0, :, 3] = 3.0
    y = np.linspace(8.0, 3.5, 100)  # walks straight at the robot, stops 1.5 m short
    lidar[0, :, 4] = y
    crossing = int(np.argmax(y - 2.0 <= 3.0))  # the first frame within 3 m (ground truth)
    track = np.ones((1, 100), bool)
    track[0, crossing - 5: crossing + 10] = False  # ... falls in a lost track: the trigger waits for the track
    eps = AuditEpisodes(lidar, track, np.zeros((1, 100, 135), np.float32), np.ones((1, 100), bool), np.zeros(1))
    snaps = tracked_snapshots(eps)
    cells = dict(zip(snaps.cell(), snaps.frame, strict=True))
    assert cells["temporal-5"] == 50 and "temporal-9" in cells and "spatial-1" not in cells
    assert cells["spatial-3"] == crossing + 10 and cells["spatial-5"] == int(np.argmax(y - 2.0 <= 5.0))


def test_the_trigger_table_probe_is_reported_but_never_gated():
    """It reads future triggers, which only the private bundle holds (public exports withhold the table)."""
    from generator.release.audit.document import gate_failures
    from generator.release.audit.profile import LIMITS_2_0

    def entry(kind, acc):
        return {"kind": kind, "reference": {"accuracy": acc}}

    result = {"limits": LIMITS_2_0, "probes": {"trigger_table": entry("withheld", 0.99),
                                               "metadata": entry("shortcut", 0.51), "summary": entry("summary", 0.92)}}
    assert gate_failures(result) == [{"probe": "metadata", "accuracy": 0.51, "limit": 0.5, "figure": "reference"}]


def test_an_audit_json_of_2_0_is_read_under_the_new_names(clean, tmp_path):
    from hint_data.audit import read_audit, write_audit

    result = audit_release(clean, resamples=0)
    json_path, card_path = write_audit(result, tmp_path / "new")
    assert read_audit(json_path) == json.loads(json.dumps(result))  # round trip
    assert "| summary |" in card_path.read_text() and "Commitment probe: not applicable" in card_path.read_text()
    old = json.loads(json_path.read_text())
    old["probes"] = {("ceiling" if p == "summary" else p): e for p, e in old["probes"].items()}
    old["gate"]["failures"] = [{"probe": "ceiling", "accuracy": 0.95, "limit": 0.92}]
    (tmp_path / "old.json").write_text(json.dumps(old))
    read = read_audit(tmp_path / "old.json")
    assert "summary" in read["probes"] and "ceiling" not in read["probes"]
    assert read["gate"]["failures"][0]["probe"] == "summary"


def test_a_broken_audit_json_is_one_paragraph(tmp_path):
    from hint_data.audit import read_audit

    (tmp_path / "a.json").write_text("{not json")
    with pytest.raises(DataError, match="cannot read the audit"):
        read_audit(tmp_path / "a.json")
    (tmp_path / "b.json").write_text("[1, 2]")
    with pytest.raises(DataError, match="not an audit document"):
        read_audit(tmp_path / "b.json")


def test_an_unregistered_release_gets_2_0s_gate_and_says_why_there_is_no_ground_truth(clean):
    from hint_data.audit import release_world
    from hint_data.release import open_release

    world, simulator, why = release_world(open_release(clean))
    assert world.limits["presence"] == 0.5 and world.commitment is None and simulator is None
    assert "not registered" in why
