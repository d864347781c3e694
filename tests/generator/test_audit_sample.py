"""The audit of a large custom build reads a bounded sample of episodes; a registered size is audited whole."""

from __future__ import annotations

import pyarrow.parquet as pq
import pytest

from generator.release.audit import folder as audit_data
from hint_data.synthetic import make_release

SIZE = {"train_per_class": 10, "test_per_class": 7, "frames": 60}


@pytest.fixture(scope="module")
def release(tmp_path_factory):
    return make_release(tmp_path_factory.mktemp("sample"), version="sample", behaviour="distinct", **SIZE)


def test_a_release_within_the_cap_is_audited_whole(release):
    for split in ("train", "val", "test"):
        chosen, total = audit_data.audit_sample(release, split)
        assert chosen is None and total > 0
    assert audit_data.sample_note(release, ("val", "test")) == ""


def test_a_larger_release_reads_the_first_episodes_of_each_class(release, monkeypatch):
    monkeypatch.setattr(audit_data, "MAX_PER_CLASS", 2)
    chosen, total = audit_data.audit_sample(release, "train")
    assert total == 3 * 6  # 60 % of 10 per class
    assert chosen == [f"tr{label}{k:03d}" for label in range(3) for k in range(2)]
    test_ids, n_test = audit_data.audit_sample(release, "test")
    labels = pq.read_table(release / "test/labels.parquet").to_pydict()
    by_id = dict(zip(labels["episode_id"], labels["label"], strict=True))
    expected = [e for lab in range(3) for e in sorted(e for e in by_id if by_id[e] == lab)[:2]]
    assert n_test == 21 and sorted(test_ids) == sorted(expected)

    data = audit_data.read_split(release, "train").episodes
    assert data.lidar.shape[0] == 6 and sorted(data.label.tolist()) == [0, 0, 1, 1, 2, 2]
    test = audit_data.read_test(release).episodes
    assert test.lidar.shape[0] == 6
    note = audit_data.sample_note(release, ("val", "test"))
    assert "at most 2 episodes per class" in note
    assert "6 of the 18 train episodes" in note and "6 of the 21 test episodes" in note


def test_the_sampled_audit_runs_and_gives_figures(release, monkeypatch):
    monkeypatch.setattr(audit_data, "MAX_PER_CLASS", 3)
    result = audit_data.audit_folder(release, ("val", "test"), resamples=20)
    for split in ("val", "test"):
        assert result[split]["probes"], split
        # audit.json says it read a sample, not only the data card
        assert result[split]["sample"]["max_per_class"] == 3
        assert result[split]["sample"]["splits"]["train"] == {"audited": 9, "episodes": 18}
        assert result[split]["sample"]["splits"]["test"] == {"audited": 9, "episodes": 21}


def test_a_whole_audit_adds_no_sample_entry(release):
    result = audit_data.audit_folder(release, ("test",), resamples=0)
    assert "sample" not in result["test"]


def test_a_build_above_the_cap_says_so_in_its_data_card(tmp_path, monkeypatch):
    """The gate of a (scripted) build larger than the cap audits the sample and its data card names it."""
    import dataclasses

    from generator.release import ReleaseOptions, build_release
    from generator.release.build import writer as writer_mod
    from generator.release.build.scripted import scripted_episodes
    from generator.release.versions import preset

    gated = dataclasses.replace(preset("mini", 10), gate=True)
    monkeypatch.setattr(writer_mod, "preset", lambda *a, **k: gated)
    monkeypatch.setattr(audit_data, "MAX_PER_CLASS", 3)
    root = build_release("mini", tmp_path, ReleaseOptions(recorder=scripted_episodes, progress=False, workers=1,
                                                          episodes_per_class=10, gate=False))
    card = (root / "DATACARD.md").read_text()
    assert "Audited on a fixed sample of at most 3 episodes per class and split" in card
    assert "9 of the 18 train episodes" in card and "9 of the 30 test episodes" in card
    assert "val episodes" not in card  # 2 validation episodes per class: within the cap, audited whole
