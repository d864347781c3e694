"""Getting releases: cache, regeneration (fake and real writer), verification, nothing half-written."""

from __future__ import annotations

import dataclasses
import json
import sys
import types

import pytest

import hint_data
from generator.release.options import ReleaseOptions
from hint_data import acquire
from hint_data.errors import ChecksumError, DownloadError, RegenerateError, UnknownVersionError
from hint_data.integrity import verify_release
from tests.hint_data.support import install, leftovers


def test_regenerate_builds_verifies_and_installs(fake_generator, hint_data_home):
    result = acquire.obtain("mini", source="regenerate", progress=False)
    assert result.how == "regenerate" and result.report.ok
    assert result.path == hint_data_home / "hint-mini"
    assert (result.path / "manifest.json").is_file()
    version, out_dir, options = fake_generator.calls[0]
    assert version == "mini" and out_dir.parent == hint_data_home and out_dir.name.startswith(".tmp-hint-mini-")
    assert options == ReleaseOptions(workers=None, progress=False)
    assert "seed 0, 2 train, 2 test episodes per class" in result.describe(), "what the manifest says was built"
    assert leftovers(hint_data_home) == []


def test_auto_falls_back_to_regeneration_when_no_mirror_is_registered(fake_generator, hint_data_home):
    result = acquire.obtain("mini", progress=False)
    assert result.how == "regenerate"
    assert any("no download mirror" in n for n in result.notes)


def test_auto_uses_the_verified_cache_without_regenerating(fake_generator, mini_source, hint_data_home):
    install(mini_source, hint_data_home)
    result = acquire.obtain("mini", progress=False)
    assert result.how == "cache" and fake_generator.calls == []
    assert hint_data.get("mini", progress=False) == hint_data_home / "hint-mini"


def test_auto_replaces_a_damaged_cached_copy(fake_generator, mini_source, hint_data_home):
    copy = install(mini_source, hint_data_home)
    (copy / "train/lidar.parquet").write_bytes(b"garbage")
    result = acquire.obtain("mini", progress=False)
    assert result.how == "regenerate" and verify_release("mini").ok
    assert any("damaged" in n for n in result.notes) and any("replaced" in n for n in result.notes)
    assert leftovers(hint_data_home) == []


def test_auto_replaces_a_partial_copy_without_manifest(fake_generator, mini_source, hint_data_home):
    copy = install(mini_source, hint_data_home)
    (copy / "manifest.json").unlink()
    result = acquire.obtain("mini", progress=False)
    assert result.how == "regenerate" and any("incomplete" in n for n in result.notes)
    assert verify_release("mini").ok


def test_failed_regeneration_leaves_nothing_in_the_cache(fake_generator, hint_data_home):
    from generator.errors import ReleaseError

    fake_generator.fail_with = ReleaseError("disk full (simulated)")
    with pytest.raises(RegenerateError, match="disk full"):
        acquire.obtain("mini", source="regenerate", progress=False)
    assert not (hint_data_home / "hint-mini").exists()
    assert [p.name for p in hint_data_home.iterdir()] == []


def test_interrupted_regeneration_leaves_nothing_in_the_cache(fake_generator, hint_data_home):
    fake_generator.fail_with = KeyboardInterrupt()
    with pytest.raises(KeyboardInterrupt):
        acquire.obtain("mini", source="regenerate", progress=False)
    assert [p.name for p in hint_data_home.iterdir()] == []


def test_failed_replacement_keeps_the_old_copy(fake_generator, mini_source, hint_data_home):
    copy = install(mini_source, hint_data_home)
    marker = copy / "DATACARD.md"
    before = marker.read_text()
    fake_generator.fail_with = RuntimeError("generator bug")
    with pytest.raises(RuntimeError):
        acquire.obtain("mini", source="regenerate", progress=False)
    assert marker.read_text() == before and verify_release("mini").ok


def test_generator_output_that_does_not_verify_is_not_installed(monkeypatch, hint_data_home):
    from hint_data.synthetic import make_release

    def broken_build(version, out_dir, options):
        root = make_release(out_dir, version=version, train_per_class=2, test_per_class=2, frames=60)
        (root / "DATACARD.md").write_text("changed after the manifest was written\n")
        return root

    module = types.ModuleType("generator.release")
    module.ReleaseOptions, module.build_release = ReleaseOptions, broken_build
    monkeypatch.setitem(sys.modules, "generator.release", module)
    with pytest.raises(ChecksumError, match="does not match its manifest"):
        acquire.obtain("mini", source="regenerate", progress=False)
    assert not (hint_data_home / "hint-mini").exists() and leftovers(hint_data_home) == []


def test_wrong_version_from_the_generator_is_refused(monkeypatch, hint_data_home):
    from hint_data.synthetic import make_release

    def other_version(version, out_dir, options):
        root = make_release(out_dir, version="other", train_per_class=2, test_per_class=2, frames=60)
        return root

    module = types.ModuleType("generator.release")
    module.ReleaseOptions, module.build_release = ReleaseOptions, other_version
    monkeypatch.setitem(sys.modules, "generator.release", module)
    with pytest.raises(ChecksumError, match="says it is version 'other'"):
        acquire.obtain("mini", source="regenerate", progress=False)
    assert not (hint_data_home / "hint-mini").exists()


def test_registry_manifest_digest_mismatch_is_a_warning_for_regeneration(fake_generator, monkeypatch,
                                                                          hint_data_home):
    from hint_data import registry

    info = registry.get_version("mini")
    pinned = dict(registry._table())
    pinned["mini"] = registry.VersionInfo(**{**info.__dict__, "manifest_sha256": "f" * 64})
    monkeypatch.setattr(registry, "_table", lambda: pinned)
    monkeypatch.setattr(acquire, "get_version", lambda v: pinned[v])
    result = acquire.obtain("mini", source="regenerate", progress=False)
    assert any("this is not the published data" in n for n in result.notes)


def test_download_source_without_mirrors_explains_the_options(hint_data_home):
    with pytest.raises(DownloadError) as err:
        acquire.obtain("mini", source="download", progress=False)
    assert "--url" in str(err.value) and "--source regenerate" in str(err.value)


def test_unknown_version_is_refused_before_anything_happens(fake_generator, hint_data_home):
    with pytest.raises(UnknownVersionError, match=r"Did you mean '1\.0'"):
        acquire.obtain("1.1", progress=False)
    assert fake_generator.calls == []


@pytest.mark.slow
def test_regenerate_mini_with_the_real_release_writer(monkeypatch, hint_data_home):
    """The generator's real writer (sensors, tables, triggers, snapshots, manifest) through hint_data.get.

    The behaviour source is the generator's scripted stand-in, so this runs in seconds and does not
    depend on trained policies; the layout and manifest are what is under test.
    """
    import generator.release as real
    from generator.release.build.scripted import scripted_episodes

    build = real.build_release
    monkeypatch.setattr(real, "build_release", lambda version, out, options: build(
        version, out, dataclasses.replace(options, recorder=scripted_episodes)))
    result = acquire.obtain("mini", source="regenerate", workers=1, progress=False)
    assert result.report.ok and result.report.files_checked > 100
    manifest = json.loads((result.path / "manifest.json").read_text())
    assert manifest["version"] == "mini" and manifest["seeds"]["base"] == 2
    assert "seed 2, 5 train, 3 test episodes per class" in result.describe()
    train = hint_data.load_train("mini", modality="both", split="train")
    assert train["label"].nunique() == 3 and len(train.columns) == 5 + 9 + 3 + 135
    snaps = list(hint_data.iter_snapshots("mini", noise=0.05, trigger_type="temporal", trigger_value=5))
    assert len(snaps) == 9 and all(s["valid"].all() for s in snaps)
    assert leftovers(hint_data_home) == []
