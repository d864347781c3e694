"""The release writer at scale: Ray executor, row-group streaming (scripted episodes on ``mini``)."""

from __future__ import annotations

import builtins
import hashlib
import subprocess
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from generator.errors import ReleaseError
from generator.release import ReleaseOptions, build_release
from generator.release.build import writer as writer_mod
from generator.release.build.scripted import scripted_episodes


def build(out: Path, **kw) -> Path:
    kw.setdefault("workers", 2)
    return build_release("mini", out, ReleaseOptions(recorder=scripted_episodes, progress=False, **kw))


def digests(root: Path) -> dict[str, str]:
    return {p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def local_mini(tmp_path_factory) -> Path:
    return build(tmp_path_factory.mktemp("local"))


@pytest.fixture(scope="module")
def ray_session():
    """One local Ray instance for the module's Ray builds (each start costs 7-25 s here)."""
    import ray

    ray.init(num_cpus=2, include_dashboard=False, configure_logging=False)
    yield ray
    ray.shutdown()


@pytest.mark.slow
def test_a_ray_build_equals_the_local_build_file_for_file(local_mini, tmp_path, ray_session):
    ray_root = build(tmp_path / "a", executor="ray", workers=2)
    local, remote = digests(local_mini), digests(ray_root)
    assert len(local) > 100 and remote == local
    assert ray_session.is_initialized()  # the caller's own Ray session is left running


@pytest.mark.slow
def test_a_failed_ray_task_is_one_paragraph_and_leaves_nothing(tmp_path, ray_session):
    import numpy as np

    with pytest.raises(ReleaseError, match=r"a Ray task failed on a chunk of the (test|train) split \(TypeError: "):
        build_release("mini", tmp_path, ReleaseOptions(recorder=np.zeros, progress=False, workers=2, executor="ray"))
    assert list(tmp_path.iterdir()) == []


def test_large_releases_stream_in_row_groups_with_the_same_content(local_mini, tmp_path, monkeypatch):
    monkeypatch.setattr(writer_mod, "ROW_GROUP_EPISODES", 4)
    root = build(tmp_path, workers=1)
    n_frames = 600
    for rel in ("train/lidar.parquet", "train/skeleton.parquet", "test/truth.parquet",
                "test/noise-0.05/lidar.parquet", "test/noise-0.10/skeleton.parquet"):
        streamed = pq.ParquetFile(root / rel)
        whole = pq.read_table(local_mini / rel)
        episodes = whole.num_rows // n_frames
        assert streamed.num_row_groups == -(-episodes // 4) > 1
        assert all(streamed.metadata.row_group(i).num_rows == 4 * n_frames for i in range(episodes // 4))
        assert streamed.read().equals(whole)
        # the same bytes as pyarrow's own writer given the whole table and that row-group size
        strings = [f.name for f in whole.schema if pa.types.is_string(f.type)]
        sink = pa.BufferOutputStream()
        pq.write_table(whole, sink, compression="zstd", use_dictionary=strings, row_group_size=4 * n_frames)
        assert (root / rel).read_bytes() == sink.getvalue().to_pybytes()
    assert not (root / writer_mod.SCRATCH).exists()


def test_without_ray_the_error_names_the_extra(tmp_path, monkeypatch):
    real_import = builtins.__import__

    def no_ray(name, *args, **kwargs):
        if name == "ray" or name.startswith("ray."):
            raise ImportError("No module named 'ray'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_ray)
    with pytest.raises(ReleaseError, match=r"needs Ray.*hint-bench\[scale\]"):
        build(tmp_path, executor="ray")
    assert list(tmp_path.iterdir()) == []


def test_an_address_without_the_ray_executor_is_refused(tmp_path):
    with pytest.raises(ReleaseError, match="--executor ray"):
        build(tmp_path, address="127.0.0.1:6379")
    assert list(tmp_path.iterdir()) == []


def test_an_unreachable_cluster_is_refused_quickly(tmp_path):
    with pytest.raises(ReleaseError, match=r"no Ray cluster answers at 127\.0\.0\.1:9"):
        build(tmp_path, executor="ray", address="127.0.0.1:9")
    with pytest.raises(ReleaseError, match=r"The 'address' parameter of build_release must be host:port .*"
                                           r"Got 'head-node' instead\. Pass the address"):
        build(tmp_path, executor="ray", address="head-node")
    assert list(tmp_path.iterdir()) == []


def test_cli_address_needs_the_ray_executor(tmp_path):
    hint_gen = Path(sys.executable).with_name("hint-gen")
    done = subprocess.run([str(hint_gen), "dataset", "--version", "mini", "--out", str(tmp_path), "--address",
                           "127.0.0.1:6379"], capture_output=True, text=True)
    assert done.returncode == 1
    assert "--executor ray" in done.stderr and "Traceback" not in done.stderr
    bad = subprocess.run([str(hint_gen), "dataset", "--version", "mini", "--out", str(tmp_path), "--executor",
                          "spark"], capture_output=True, text=True)
    assert bad.returncode == 2 and "spark" in bad.stderr


def test_a_local_ray_instance_runs_its_workers_at_the_local_executors_priority():
    """Ray's default worker niceness (15) would let any other job take the CPU from a local Ray build."""
    from generator.release.build import ray_executor

    calls = []

    class FakeRay:
        @staticmethod
        def is_initialized():
            return False

        @staticmethod
        def init(**kwargs):
            calls.append(kwargs)

    assert ray_executor._start(FakeRay, 2, None) is True
    assert calls[0]["num_cpus"] == 2 and calls[0]["_system_config"] == {"worker_niceness": 0}


def test_local_workers_are_forked_only_on_linux(monkeypatch):
    from generator.release.build import executors

    for platform, method in (("linux", "fork"), ("darwin", "spawn"), ("win32", "spawn")):
        monkeypatch.setattr(executors.sys, "platform", platform)
        assert executors.start_method() == method


@pytest.mark.slow
def test_spawned_local_workers_build_the_same_release(local_mini, tmp_path, monkeypatch):
    """Off Linux the local workers are spawned, not forked; the build is the same file for file."""
    from generator.release.build import executors

    asked: list[str] = []
    monkeypatch.setattr(executors, "start_method", lambda: asked.append("spawn") or "spawn")
    assert digests(build(tmp_path / "spawned")) == digests(local_mini)
    assert asked  # the pool was made, with spawn
