"""The audit of a world with a commitment time, end to end on a scripted build (``mini``'s size, 10 episodes a class).

The scripted stand-in walks each class to its own goal from spawn, and :func:`committing_recorder`
gives every episode a commitment frame drawn from its seed (what a 3.0 world records), written
into ``test/truth.parquet``: so the commitment probe must find the classes apart before
"commitment", the gate must name it, and the latent ceiling must be computed on every cell.
"""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from generator.config import load_world
from generator.errors import ReleaseError
from generator.release import ReleaseOptions, build_release, versions
from generator.release.audit.ceiling import glance_accuracy
from generator.release.audit.folder import audit_folder
from generator.release.audit.markdown import audit_markdown
from generator.release.audit.profile import LIMITS_3_0, AuditWorld, CommitModel, GlanceModel, LeadModel
from generator.release.audit.truth import Simulator
from generator.release.build.scripted import scripted_episodes
from generator.release.build.simulate import episode_source
from tests.generator.audit_toys import commit_frame_of, committing_recorder

PER_CLASS = 10
CONFIG = load_world("2.0")
WORLD = AuditWorld(name="toy-3.0", limits=LIMITS_3_0, legacy=False, spatial=(2, 3, 4, 5),
                   commitment=CommitModel(max_s=7.0), glances=GlanceModel(3.0, (0.15, 0.8, 0.3), 10),
                   lead=LeadModel(0.8, 0.4, 0.2, 1.5), config=CONFIG)


def _simulator(recorder=scripted_episodes) -> Simulator:
    return Simulator(episode_source(committing_recorder(recorder)), CONFIG, versions.preset("mini").seed, PER_CLASS)


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    root = build_release("mini", tmp_path_factory.mktemp("r3"), ReleaseOptions(
        recorder=committing_recorder(scripted_episodes), progress=False, workers=1, episodes_per_class=PER_CLASS))
    p = versions.preset("mini", PER_CLASS)
    key = versions.seed_id_key(p.version, p.seed)
    seed_of = {versions.test_episode_id(p.version, p.seed, label, k, key):
               versions.episode_seed(p.seed, "test", label, k) for label in range(3) for k in range(PER_CLASS)}
    truth = pq.read_table(root / "test/truth.parquet")
    commit = commit_frame_of(np.array([seed_of[e] for e in truth.column("episode_id").to_pylist()]))
    pq.write_table(truth.append_column("commit_frame", pa.array(commit, pa.int32())), root / "test/truth.parquet")
    return root


@pytest.fixture(scope="module")
def audited(release):
    return audit_folder(release, ("val", "test"), resamples=100, world=WORLD, simulator=_simulator())


def test_the_commitment_probe_trains_on_its_own_ground_truth_and_finds_distinct_classes(audited):
    for split in ("val", "test"):
        entry = audited[split]["probes"]["commitment"]
        assert entry["applicable"] and entry["fit_on"]["episodes"] == 1500
        assert entry["all"]["n"] > 0 and entry["all"]["accuracy"] > 0.6  # the scripted classes part from spawn
    failures = {f["probe"]: f for f in audited["val"]["gate"]["failures"]}
    assert failures["commitment"]["limit"] == 0.38 and failures["commitment"]["figure"] == "all"


def test_the_latent_ceiling_is_computed_on_every_cell_of_the_release(audited):
    for split in ("val", "test"):
        entry = audited[split]["probes"]["latent_ceiling"]
        assert entry["applicable"] and entry["method"] == "exact"
        assert set(entry["triggers"]) == {"spatial-2", "spatial-3", "spatial-4", "spatial-5", *(
            f"temporal-{t}" for t in (1, 3, 5, 7, 9))}
        t1 = entry["triggers"]["temporal-1"]
        # every toy commitment comes 2 s or more after 1 s, beyond the longest lead: glances alone, the exact
        # figure of 11 frames
        assert entry["before_commitment"]["temporal-1"] == 1.0
        assert t1["accuracy"] == pytest.approx(glance_accuracy(11, WORLD.glances), abs=1e-4)
        assert entry["triggers"]["temporal-9"]["accuracy"] == 1.0  # everyone has committed by 7 s
        for cell in entry["triggers"].values():
            assert cell["n"] == 0 or 1 / 3 <= cell["accuracy"] <= 1.0
    assert "spatial-1" not in audited["test"]["probes"]["presence"]["triggers"]


def test_the_card_shows_the_commitment_probe_and_the_ceiling(audited):
    text = audit_markdown(audited)
    assert "| commitment (before commitment) |" in text and "| latent_ceiling |" in text
    assert "Commitment probe over every window before commitment" in text
    assert "shortcut probe at most 45 %" in text and "gate FAILED" in text


def test_hint_data_audit_reproduces_the_figures_and_round_trips_audit_json(release, audited, tmp_path):
    from hint_data.audit import audit_release, read_audit, write_audit

    val = audit_release(release, split="val", resamples=100, world=WORLD, simulator=_simulator())
    assert val["probes"] == audited["val"]["probes"]
    json_path, _ = write_audit(val, tmp_path)
    assert read_audit(json_path) == json.loads(json.dumps(val))


def test_a_simulator_that_does_not_reproduce_the_release_is_refused(release):
    def other(labels, seeds, config=None, **kwargs):
        return scripted_episodes(labels, seeds + 1, config=config, **kwargs)

    with pytest.raises(ReleaseError, match="did not reproduce the actions"):
        audit_folder(release, ("val",), resamples=0, world=WORLD, simulator=_simulator(other))


def test_without_a_simulator_the_two_entries_say_why(release):
    result = audit_folder(release, ("test",), resamples=0, world=WORLD, simulator=None,
                          unavailable="the release was made by a stand-in")
    for probe in ("commitment", "latent_ceiling"):
        entry = result["test"]["probes"][probe]
        assert not entry["applicable"] and entry["reason"] == "the release was made by a stand-in"
    assert "commitment" not in {f["probe"] for f in result["test"]["gate"]["failures"]}


@pytest.mark.slow
def test_a_3_0_build_audits_itself_on_its_own_ground_truth(tmp_path):
    """The real 3.0 world (its scripted controller, 10 episodes a class): the build simulates its ground truth,
    writes audit.json into the release, and hint-data audit reproduces it given the same recorder."""
    import functools

    from generator.agents.scripted import ScriptedPolicy
    from generator.policy_io import CONTROLLER
    from generator.recorder import record_episodes
    from generator.release.audit.profile import audit_world
    from hint_data.audit import audit_release

    world3 = load_world("3.0")
    recorder = functools.partial(record_episodes, policies={CONTROLLER: ScriptedPolicy(CONTROLLER, world3)})
    root = build_release("3.0", tmp_path, ReleaseOptions(recorder=recorder, progress=False, workers=1,
                                                         episodes_per_class=PER_CLASS, gate=False))
    document = json.loads((root / "audit.json").read_text())
    assert document["version"] == "3.0" and document["gate"] == "skipped (--no-gate)"
    for split in ("val", "test"):
        probes = document[split]["probes"]
        assert probes["commitment"]["applicable"] and probes["commitment"]["fit_on"]["episodes"] == 1500
        assert probes["commitment"]["all"]["n"] > 0
        assert set(probes["latent_ceiling"]["triggers"]) == {f"spatial-{r}" for r in (2, 3, 4, 5)} | {
            f"temporal-{t}" for t in (1, 3, 5, 7, 9)}
        assert 1 / 3 < probes["latent_ceiling"]["reference"]["accuracy"] <= 1.0
    card = (root / "DATACARD.md").read_text()
    assert "## Audit: shortcuts, modalities, fingerprint and latent ceiling" in card and "| ceiling |" not in card
    # its own world and recorder: the same figures; the release's own (a stand-in recorder): not simulated again
    p = versions.preset("3.0", PER_CLASS)
    simulator = Simulator(episode_source(recorder), world3, p.seed, p.train_per_class)
    val = audit_release(root, split="val", world=audit_world("3.0", world3, p.spatial_triggers), simulator=simulator)
    assert val["probes"] == document["val"]["probes"]
    own = audit_release(root, split="val", resamples=0)
    assert not own["probes"]["commitment"]["applicable"] and "recorder" in own["probes"]["commitment"]["reason"]
