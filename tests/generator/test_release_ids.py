"""Test episode ids from an id key (docs/design.md section 11), on a tiny scripted ``mini``."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from generator.errors import ReleaseError
from generator.release import ReleaseOptions, build_release, versions
from generator.release.build.scripted import scripted_episodes
from generator.release.build.simulate import make_chunks

PER_CLASS = 2


def build(out: Path, key: Path | None = None) -> Path:
    return build_release("mini", out, ReleaseOptions(recorder=scripted_episodes, progress=False, workers=1,
                                                     episodes_per_class=PER_CLASS, id_key_file=key))


def all_files(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def ids_of(root: Path) -> list[str]:
    return pq.read_table(root / "test" / "labels.parquet").column("episode_id").to_pylist()


@pytest.fixture(scope="module")
def keys(tmp_path_factory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("keys")
    a, b = folder / "a.key", folder / "b.key"
    a.write_bytes(bytes(range(32)))
    b.write_bytes(bytes(range(1, 33)))
    return a, b


@pytest.fixture(scope="module")
def built(tmp_path_factory, keys) -> dict[str, Path]:
    return {"a": build(tmp_path_factory.mktemp("a"), keys[0]), "a2": build(tmp_path_factory.mktemp("a2"), keys[0]),
            "b": build(tmp_path_factory.mktemp("b"), keys[1]), "seed": build(tmp_path_factory.mktemp("seed"))}


def test_same_key_gives_the_same_bytes(built):
    assert all_files(built["a"]) == all_files(built["a2"])


def test_another_key_gives_other_ids_for_the_same_episodes(built):
    a, b, seed = (set(ids_of(built[k])) for k in ("a", "b", "seed"))
    assert len(a) == len(b) == len(seed) == 3 * PER_CLASS
    assert not a & b and not a & seed and not b & seed
    for root in built.values():  # files stay sorted by id
        ids = ids_of(root)
        assert ids == sorted(ids)
        assert all(len(i) == 12 and int(i, 16) >= 0 for i in ids)
    # the episodes themselves are the same: identical training tables whatever the key
    assert (built["a"] / "train/lidar.parquet").read_bytes() == (built["b"] / "train/lidar.parquet").read_bytes()


def test_ids_are_not_the_public_recipe_of_label_and_index(built):
    p = versions.preset("mini")
    recipe = {hashlib.sha256(f"hint-mini:test:{p.seed}:{label}:{k}".encode()).hexdigest()[:12]
              for label in range(3) for k in range(PER_CLASS)}
    for root in built.values():
        assert not recipe & set(ids_of(root))


def test_the_key_is_never_written_into_the_release(built, keys):
    key = keys[0].read_bytes()
    for data in all_files(built["a"]).values():
        assert key not in data and key.hex().encode() not in data
    ids_a = json.loads((built["a"] / "manifest.json").read_text())["ids"]
    ids_b = json.loads((built["b"] / "manifest.json").read_text())["ids"]
    assert ids_a["rule"] == "keyed" and ids_a["key"] == "file" and ids_a["key_check"] != ids_b["key_check"]
    assert json.loads((built["seed"] / "manifest.json").read_text())["ids"]["key"] == "seed"


def test_a_folder_built_with_another_key_is_not_taken_for_this_release(built, keys):
    with pytest.raises(ReleaseError, match="different release"):
        build(built["a"].parent, keys[1])


def test_version_1_0_keeps_its_recipe_ids():
    p = versions.preset("1.0")
    assert p.ids == "recipe"
    chunk = make_chunks("1.0", p.seed, "test", 2, (0.0,))[0]
    assert chunk.episode_ids[0] == hashlib.sha256(f"hint-1.0:test:{p.seed}:0:0".encode()).hexdigest()[:12]
    assert versions.test_episode_id("1.0", p.seed, 0, 0) == chunk.episode_ids[0]
    assert "id_key" not in repr(make_chunks("mini", 2, "test", 2, (0.0,), b"k" * 32)[0])  # keys stay out of logs


def test_bad_key_files_and_a_key_for_1_0_are_refused(tmp_path, keys):
    short = tmp_path / "short.key"
    short.write_bytes(b"secret")
    with pytest.raises(ReleaseError, match="at least 16"):
        build(tmp_path / "out", short)
    with pytest.raises(ReleaseError, match="cannot read the id key file"):
        build(tmp_path / "out", tmp_path / "missing.key")
    with pytest.raises(ReleaseError, match=r"recipe ids of 1\.0"):
        build_release("1.0", tmp_path / "out", ReleaseOptions(recorder=scripted_episodes, progress=False,
                                                              id_key_file=keys[0]))
    assert not (tmp_path / "out" / "hint-mini").exists()
