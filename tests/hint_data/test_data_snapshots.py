"""Snapshot loading never runs code from a file: digest lock, restricted unpickler, structure check."""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import subprocess

import numpy as np
import pytest

import hint_data
from hint_data.errors import ChecksumError, CorruptFileError, InvalidParameterError, UnsafeFileError
from hint_data.snapshots import decode_snapshot, safe_loads
from tests.hint_data.support import install


def _first_snapshot(root):
    return sorted((root / "test/noise-0.00/triggers/spatial").glob("*.pkl"))[0]


def _plant(root, path, data: bytes) -> None:
    """Replace ``path`` with ``data`` and update the manifest so the digest lock passes (tests the unpickler)."""
    path.write_bytes(data)
    manifest_path = root / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    rel = path.relative_to(root).as_posix()
    for entry in manifest["files"]:
        if entry["path"] == rel:
            entry["sha256"] = hashlib.sha256(data).hexdigest()
            entry["size"] = len(data)
    manifest_path.write_text(json.dumps(manifest))


class _RunsCommand:
    def __init__(self, command: str):
        self.command = command

    def __reduce__(self):
        return (os.system, (self.command,))


class _RunsEval:
    def __reduce__(self):
        return (eval, ("__import__('os').system('true')",))


class _RunsPopen:
    def __reduce__(self):
        return (subprocess.Popen, (["true"],))


def test_snapshot_loads_with_schema_types(mini_source):
    snap = hint_data.load_snapshot(_first_snapshot(mini_source))
    assert snap["lidar"].dtype == np.float32 and snap["lidar"].shape == (30, 9)
    assert snap["skeleton"].shape == (30, 135) and snap["valid"].dtype == bool
    assert snap["label_name"] in ("adversarial", "collaborative", "neutral")


def test_pickle_crafted_to_run_a_command_is_refused_and_the_command_does_not_run(mini_source, tmp_path):
    root = install(mini_source, tmp_path / "copy")
    marker = tmp_path / "PWNED"
    target = _first_snapshot(root)
    _plant(root, target, pickle.dumps({"snapshot_id": _RunsCommand(f"touch {marker}")}, protocol=5))
    with pytest.raises(UnsafeFileError) as err:
        hint_data.load_snapshot(target)
    assert "system" in str(err.value) and "refused" in str(err.value)
    assert not marker.exists(), "the command in the pickle must not run"
    with pytest.raises(UnsafeFileError):
        list(hint_data.iter_snapshots(root, noise=0.0))
    assert not marker.exists()


def test_tampered_snapshot_fails_the_digest_lock_before_unpickling(mini_source, tmp_path):
    root = install(mini_source, tmp_path / "copy")
    marker = tmp_path / "PWNED"
    target = _first_snapshot(root)
    target.write_bytes(pickle.dumps(_RunsCommand(f"touch {marker}"), protocol=5))  # manifest not updated
    with pytest.raises(ChecksumError, match="not unpickled"):
        hint_data.load_snapshot(target)
    assert not marker.exists()


@pytest.mark.parametrize("payload", [_RunsEval(), _RunsPopen()], ids=["builtins.eval", "subprocess.Popen"])
def test_other_callables_are_refused(payload):
    with pytest.raises(UnsafeFileError, match="refused"):
        safe_loads(pickle.dumps(payload, protocol=5), "crafted.pkl")


def test_protocol_0_global_opcode_is_refused(tmp_path):
    marker = tmp_path / "PWNED"
    crafted = f"cos\nsystem\n(S'touch {marker}'\ntR.".encode()
    with pytest.raises(UnsafeFileError, match=r"os\.system"):
        safe_loads(crafted, "crafted.pkl")
    assert not marker.exists()


def test_numpy_arrays_of_every_layout_round_trip():
    value = {
        "c": np.arange(12, dtype=np.float32).reshape(3, 4),
        "f": np.asfortranarray(np.ones((3, 2))),
        "strided": np.arange(20.0)[::3],
        "bool": np.array([True, False]),
        "scalar": np.float64(2.5),
        "nested": [1, (2.0, "x"), {"s": {1, 2}}],
    }
    for protocol in (3, 4, 5):  # protocol 2 stores bytes through _codecs.encode, which is not admitted
        loaded = safe_loads(pickle.dumps(value, protocol=protocol))
        for key in ("c", "f", "strided", "bool"):
            np.testing.assert_array_equal(loaded[key], value[key])
        assert loaded["scalar"] == 2.5 and loaded["nested"] == value["nested"]


def test_out_of_band_buffers_are_refused():
    data = pickle.dumps(np.arange(10), protocol=5, buffer_callback=lambda buffer: None)
    with pytest.raises(CorruptFileError, match="not a readable snapshot"):
        safe_loads(data, "oob.pkl")


def test_truncated_pickle_is_a_clear_error(mini_source):
    data = _first_snapshot(mini_source).read_bytes()
    with pytest.raises(CorruptFileError, match="not a readable snapshot"):
        safe_loads(data[: len(data) // 2], "half.pkl")


def test_structure_is_checked_against_the_snapshot_schema(mini_source):
    good = hint_data.load_snapshot(_first_snapshot(mini_source))
    wrong_dtype = dict(good, lidar=good["lidar"].astype(np.float64))
    with pytest.raises(CorruptFileError, match="'lidar' must be a float32 array"):
        decode_snapshot(pickle.dumps(wrong_dtype, protocol=5), "x.pkl")
    wrong_shape = dict(good, skeleton=good["skeleton"][:, :100])
    with pytest.raises(CorruptFileError, match="'skeleton' must have shape"):
        decode_snapshot(pickle.dumps(wrong_shape, protocol=5), "x.pkl")
    extra = dict(good, secret="x")
    with pytest.raises(CorruptFileError, match="unexpected keys"):
        decode_snapshot(pickle.dumps(extra, protocol=5), "x.pkl")
    with pytest.raises(CorruptFileError, match="not a dict"):
        decode_snapshot(pickle.dumps([1, 2], protocol=5), "x.pkl")


def test_file_outside_a_release_needs_a_trusted_digest(mini_source, tmp_path):
    loose = tmp_path / "loose.pkl"
    data = _first_snapshot(mini_source).read_bytes()
    loose.write_bytes(data)
    with pytest.raises(UnsafeFileError, match="not inside a release"):
        hint_data.load_snapshot(loose)
    assert hint_data.load_snapshot(loose, sha256=hashlib.sha256(data).hexdigest())["frame"] >= 0


def test_unlisted_file_inside_a_release_is_refused(mini_source, tmp_path):
    root = install(mini_source, tmp_path / "copy")
    stray = root / "test/noise-0.00/triggers/spatial/stray.pkl"
    stray.write_bytes(_first_snapshot(root).read_bytes())
    with pytest.raises(UnsafeFileError, match="not listed"):
        hint_data.load_snapshot(stray)


def test_iter_snapshots_follows_the_trigger_index(mini_source):
    triggers = hint_data.load_triggers(mini_source)
    spatial3 = triggers[(triggers["trigger_type"] == "spatial") & (triggers["trigger_value"] == 3)]
    snaps = list(hint_data.iter_snapshots(mini_source, noise=0.1, trigger_type="spatial", trigger_value=3))
    assert [s["snapshot_id"] for s in snaps] == spatial3["snapshot_id"].tolist()
    assert {s["noise"] for s in snaps} == {0.1}
    assert len(list(hint_data.iter_snapshots(mini_source))) == len(triggers)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"noise": 0.2}, "The 'noise' parameter of iter_snapshots must be one of 0.0, 0.05, 0.1. Got 0.2 instead. "
                         "The test inputs are released at these sigmas only."),
        ({"trigger_type": "spacial"},
         "The 'trigger_type' parameter of iter_snapshots must be one of 'spatial', 'temporal' or None. "
         "Got 'spacial' instead. Did you mean 'spatial'? None selects both kinds."),
        ({"trigger_type": "temporal", "trigger_value": 2},
         "The 'trigger_value' parameter of iter_snapshots must be one of 1, 3, 5, 7, 9 or None. Got 2 instead. "
         "Spatial values are metres, temporal values seconds; None selects every value."),
    ],
    ids=["noise", "trigger_type", "trigger_value"],
)
def test_iter_snapshots_validates_arguments_eagerly(mini_source, kwargs, message):
    with pytest.raises(InvalidParameterError) as err:
        hint_data.iter_snapshots(mini_source, **kwargs)  # raised on the call, not at the first next()
    assert str(err.value) == message
