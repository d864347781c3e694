"""A small synthetic release in the exact release layout (docs/design.md section 5), in seconds.

Like scikit-learn's ``make_classification``: data made to a recipe, for trying a model plugin or a
pipeline end to end (``hint-eval train``, ``run``, ``score``, ``leaderboard`` with ``--data FOLDER``)
on the core install, without the simulator and without downloading anything::

    from hint_data.synthetic import make_release

    release = make_release("/tmp/releases")            # /tmp/releases/hint-synthetic/
    # hint-eval train --models geo --data /tmp/releases/hint-synthetic --quick

It is *not* the simulator: people move on simple kinematic paths (collaborative toward the robot,
adversarial toward a drop-off corner keeping clear of the robot, neutral wandering), enough signal
for a model to learn something and for metrics, loaders and validators to have work to do. The
toolkit's own tests and benchmarks use it (tests/conftest.py's ``fake_release``, bench/bench_eval.py).

Every file follows the layout and dtypes of a real release (``schemas/layout.json``): episode_id
string, frame int32, t float64, split string, label int8, state and skeleton columns float32,
track_valid bool, a1/a2 float32, trigger_value int32; the manifest lists every file with its size,
sha256 and row count and is written last, so ``hint-data verify`` accepts the folder.
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

import schemas
from hint_data.errors import InvalidParameterError
from schemas.kit.params import Interval, Matches, OneOf, Param
from schemas.kit.sha256 import sha256_bytes, sha256_file
from schemas.registry import VERSION_RE

LAYOUT: dict[str, Any] = schemas.layout()
STATE: list[str] = LAYOUT["lidar_state_columns"]
SKELETON: list[str] = [LAYOUT["skeleton_column_format"].format(i) for i in range(LAYOUT["skeleton_columns_count"])]
ROBOT = np.array([3.0, 2.0])
GENERATOR_VERSION = "synthetic"
"""The generator version a synthetic release's manifest and Parquet metadata name (no simulator wrote it)."""

BEHAVIOURS: tuple[str, ...] = ("distinct", "identical", "presence")
"""``distinct``: each class moves its own way; ``identical``: every class moves and looks the same (nothing to
learn); ``presence``: identical, but adversarial people are never detected nor tracked (a planted shortcut that a
shortcut audit must find)."""

VERSION = Param("version", Matches(VERSION_RE.pattern, "a version id (letters, digits, '.', '_' or '-', starting "
                                                       "with a letter or digit)"),
                caller="make_release",
                fix="The release is written to ROOT/hint-<version>/; 'synthetic' is the default.")
TRAIN_PER_CLASS = Param("train_per_class", Interval(int, 1), caller="make_release",
                        fix="Training episodes per class; they are split 60/20/20 into train, val and test.")
TEST_PER_CLASS = Param("test_per_class", Interval(int, 1), caller="make_release",
                       fix="Test episodes per class (a real release has 100).")
FRAMES = Param("frames", Interval(int, 20, LAYOUT["episode_frames"]), caller="make_release",
               fix=f"Frames per episode at {LAYOUT['rate_hz']} Hz: from 20 (2 s) up to a real release's "
                   f"{LAYOUT['episode_frames']}.")
SEED = Param("seed", Interval(int, 0, 2**32 - 1), caller="make_release", fix="Any integer seed; 0 is the default.")
BEHAVIOUR = Param("behaviour", OneOf(BEHAVIOURS), caller="make_release",
                  fix="'distinct' gives classes a model can tell apart; 'identical' and 'presence' test audits.")


def make_release(
    root: str | Path, version: str = "synthetic", *, train_per_class: int = 5, test_per_class: int = 4,
    frames: int = 200, seed: int = 0, behaviour: str = "distinct",
) -> Path:
    """Write a synthetic release to ``root/hint-<version>/`` and return that folder.

    ``train_per_class`` and ``test_per_class`` episodes of each class, ``frames`` frames each (at 10 Hz), drawn
    from ``seed``: the same arguments write the same files. ``behaviour`` is one of :data:`BEHAVIOURS`. Files of an
    earlier release in the folder are replaced; the manifest is written last, so the folder reads as incomplete
    until the whole release is there. A bad argument raises :class:`hint_data.errors.InvalidParameterError`.
    """
    version = VERSION.check(version, InvalidParameterError)
    train_per_class = TRAIN_PER_CLASS.check(train_per_class, InvalidParameterError)
    test_per_class = TEST_PER_CLASS.check(test_per_class, InvalidParameterError)
    frames = FRAMES.check(frames, InvalidParameterError)
    seed = SEED.check(seed, InvalidParameterError)
    behaviour = BEHAVIOUR.check(behaviour, InvalidParameterError)

    out = Path(root) / f"hint-{version}"
    (out / LAYOUT["files"]["manifest"]).unlink(missing_ok=True)  # incomplete until the new one is written
    rng = np.random.default_rng(seed)
    write = _Writer(out, version)
    _write_train(write, rng, train_per_class, frames, behaviour)
    episodes = _test_episodes(rng, seed, test_per_class, frames, behaviour)
    triggers = _write_test_tables(write, episodes, frames)
    for noise in LAYOUT["noise_levels"]:
        _write_noisy_inputs(write, rng, episodes, triggers, noise, frames)
    (out / LAYOUT["files"]["datacard"]).write_text(f"# Synthetic release {version}\n\n"
                                                    "Made by hint_data.synthetic.make_release, not by the simulator.\n")
    _write_manifest(out, version, seed, train_per_class, test_per_class, len(triggers))
    return out


# ---- episodes --------------------------------------------------------------------------------------------------------
def _trajectory(label: int, frames: int, rng: np.random.Generator) -> np.ndarray:
    """Human (x, y) path of ``frames`` steps at 10 Hz for class ``label``."""
    pos = np.array([rng.uniform(0.8, 5.2), rng.uniform(8.0, 9.5)])
    if label == 1:
        goal = ROBOT + np.array([0.0, 0.8])
    elif label == 0:
        goal = np.array([0.8 if rng.random() < 0.5 else 5.2, 0.8])
    else:
        goal = np.array([rng.uniform(0.8, 5.2), rng.uniform(3.0, 9.0)])
    out = np.empty((frames, 2))
    for i in range(frames):
        step = goal - pos
        if label == 0:  # bend around the robot's keep-out disc
            away = pos - ROBOT
            dist = np.linalg.norm(away)
            if dist < 2.0:
                step = step + 2.0 * away / max(dist, 1e-6)
        if label == 2 and np.linalg.norm(step) < 0.3:
            goal = np.array([rng.uniform(0.8, 5.2), rng.uniform(3.0, 9.0)])
        norm = np.linalg.norm(step)
        pos = pos + (0.1 * min(1.2, norm * 2) * step / max(norm, 1e-6)) + rng.normal(0, 0.005, 2)
        out[i] = pos
    return out


def _episode(label: int, frames: int, rng: np.random.Generator, behaviour: str) -> dict[str, np.ndarray]:
    """One episode's robot + human state (9 columns), skeleton (135), distance, yaw and tracking flags."""
    xy = _trajectory(label if behaviour == "distinct" else 2, frames, rng)
    vel = np.gradient(xy, 0.1, axis=0)
    yaw = np.arctan2(vel[:, 1], vel[:, 0])
    wz = np.gradient(np.unwrap(yaw), 0.1)
    state = np.column_stack(
        [np.full(frames, 3.0), np.full(frames, 2.0), np.full(frames, np.pi / 2), xy, yaw, vel, wz]
    ).astype(np.float32)
    skel = np.zeros((frames, len(SKELETON)), np.float32)
    shift = label * 0.01 if behaviour == "distinct" else 0.0
    skel[:, :132] = rng.normal(0, 0.1, (frames, 132)) + state[:, [3]] * 0.1 + shift
    tracked = np.ones(frames, bool)
    if behaviour == "presence" and label == 0:  # the leak: adversarial people are never seen
        skel[:] = 0.0
        tracked[:] = False
    return {"state": state, "skeleton": skel, "d": np.linalg.norm(xy - ROBOT, axis=1), "tracked": tracked}


def _test_episodes(rng: np.random.Generator, seed: int, per_class: int, frames: int,
                   behaviour: str) -> list[tuple[str, int, dict[str, np.ndarray]]]:
    """``(episode_id, label, episode)`` of the test set, sorted by their opaque ids (not grouped by class)."""
    episodes = []
    for label in range(3):
        for k in range(per_class):
            eid = sha256_bytes(f"{seed}-{label}-{k}".encode())[:10]
            episodes.append((eid, label, _episode(label, frames, rng, behaviour)))
    return sorted(episodes, key=lambda e: e[0])


# ---- tables ----------------------------------------------------------------------------------------------------------
class _Writer:
    """Writes the release's Parquet files with the version stamps a real release carries."""

    def __init__(self, out: Path, version: str) -> None:
        self.out, self.version = out, version

    def __call__(self, df: pd.DataFrame, name: str) -> None:
        path = self.out / name
        path.parent.mkdir(parents=True, exist_ok=True)
        table = pa.Table.from_pandas(df, preserve_index=False)
        meta = dict(table.schema.metadata or {})
        meta.update({b"hint.dataset_version": self.version.encode(),
                     b"hint.format_version": LAYOUT["format_version"].encode(),
                     b"hint.config_digest": b"0" * 64, b"hint.generator_version": GENERATOR_VERSION.encode()})
        pq.write_table(table.replace_schema_metadata(meta), path)


def _frame_table(eid: str, frames: int) -> pd.DataFrame:
    df = pd.DataFrame({"episode_id": eid, "frame": np.arange(frames, dtype=np.int32)})
    df["t"] = df["frame"].to_numpy() / LAYOUT["rate_hz"]
    return df


def _write_train(write: _Writer, rng: np.random.Generator, per_class: int, frames: int, behaviour: str) -> None:
    """train/lidar.parquet and train/skeleton.parquet: ``per_class`` labelled episodes per class, split 60/20/20."""
    lidar_rows, skel_rows = [], []
    for label in range(3):
        for k in range(per_class):
            ep = _episode(label, frames, rng, behaviour)
            split = "train" if k < 0.6 * per_class else ("val" if k < 0.8 * per_class else "test")
            base = _frame_table(f"tr{label}{k:03d}", frames)
            base["split"] = split
            base["label"] = np.int8(label)
            lid = pd.concat([base, pd.DataFrame(ep["state"], columns=STATE)], axis=1)
            lid["track_valid"] = ep["tracked"]
            lid["a1"] = np.float32(0.5)
            lid["a2"] = np.float32(0.0)
            lidar_rows.append(lid)
            skel_rows.append(pd.concat([base, pd.DataFrame(ep["skeleton"], columns=SKELETON)], axis=1))
    write(pd.concat(lidar_rows, ignore_index=True), LAYOUT["files"]["train_lidar"])
    write(pd.concat(skel_rows, ignore_index=True), LAYOUT["files"]["train_skeleton"])


def _write_test_tables(write: _Writer, episodes: list, frames: int) -> pd.DataFrame:
    """test/labels, test/truth and test/triggers; returns the triggers table."""
    write(pd.DataFrame({"episode_id": [e[0] for e in episodes],
                        "label": np.array([e[1] for e in episodes], np.int8)}), LAYOUT["files"]["test_labels"])
    truth, triggers = [], []
    for eid, label, ep in episodes:
        df = _frame_table(eid, frames)
        df[["x_R", "y_R", "yaw_R", "x_H", "y_H", "yaw_H"]] = ep["state"][:, :6].astype(np.float64)
        df["d_HR"] = ep["d"]
        df["phase"] = "walk"
        truth.append(df)
        for r in LAYOUT["triggers"]["spatial"]:
            hit = np.flatnonzero(ep["d"] <= r)
            if hit.size:
                triggers.append((f"{eid}-s{r}", eid, "spatial", r, int(hit[0]), label))
        for tau in LAYOUT["triggers"]["temporal"]:
            if LAYOUT["rate_hz"] * tau < frames:
                triggers.append((f"{eid}-t{tau}", eid, "temporal", tau, LAYOUT["rate_hz"] * tau, label))
    write(pd.concat(truth, ignore_index=True), LAYOUT["files"]["test_truth"])
    trig = pd.DataFrame(triggers, columns=["snapshot_id", "episode_id", "trigger_type", "trigger_value", "frame",
                                           "label"])
    trig["trigger_value"] = trig["trigger_value"].astype(np.int32)
    trig["frame"] = trig["frame"].astype(np.int32)
    trig.insert(5, "t", trig["frame"] / LAYOUT["rate_hz"])
    trig["label"] = trig["label"].astype(np.int8)
    write(trig, LAYOUT["files"]["test_triggers"])
    return trig


def _write_noisy_inputs(write: _Writer, rng: np.random.Generator, episodes: list, triggers: pd.DataFrame,
                        noise: float, frames: int) -> None:
    """test/noise-<sigma>/: the model inputs with Gaussian noise of ``noise`` m, and one snapshot per trigger."""
    lid_rows, sk_rows, noisy = [], [], {}
    for eid, _label, ep in episodes:
        state = ep["state"].copy()
        state[:, [3, 4]] += rng.normal(0, noise, (frames, 2)).astype(np.float32)
        skel = ep["skeleton"] + rng.normal(0, noise, ep["skeleton"].shape).astype(np.float32)
        noisy[eid] = (state, skel)
        lid = pd.concat([_frame_table(eid, frames), pd.DataFrame(state, columns=STATE)], axis=1)
        lid["track_valid"] = ep["tracked"]
        lid_rows.append(lid)
        sk_rows.append(pd.concat([_frame_table(eid, frames), pd.DataFrame(skel, columns=SKELETON)], axis=1))
    files = LAYOUT["files"]
    write(pd.concat(lid_rows, ignore_index=True), files["test_lidar"].format(noise=noise))
    write(pd.concat(sk_rows, ignore_index=True), files["test_skeleton"].format(noise=noise))
    window = LAYOUT["window"]
    for row in triggers.itertuples(index=False):
        state, skel = noisy[row.episode_id]
        f = int(row.frame)
        lo = max(0, f - window + 1)
        pad = window - (f - lo + 1)
        lidar = np.zeros((window, len(STATE)), np.float32)
        sk_w = np.zeros((window, len(SKELETON)), np.float32)
        valid = np.zeros(window, bool)
        lidar[pad:], sk_w[pad:], valid[pad:] = state[lo : f + 1], skel[lo : f + 1], True
        snap = {
            "snapshot_id": row.snapshot_id, "episode_id": row.episode_id, "trigger_type": row.trigger_type,
            "trigger_value": int(row.trigger_value), "frame": f, "t": f / LAYOUT["rate_hz"], "noise": float(noise),
            "version": write.version, "label": int(row.label), "label_name": LAYOUT["labels"][row.label],
            "lidar": lidar, "skeleton": sk_w, "valid": valid,
        }
        path = write.out / files["snapshot"].format(noise=noise, trigger_type=row.trigger_type,
                                                    snapshot_id=row.snapshot_id)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(pickle.dumps(snap, protocol=5))


def _write_manifest(out: Path, version: str, seed: int, train_per_class: int, test_per_class: int,
                    snapshots: int) -> None:
    """manifest.json, last: every file with its size, sha256 and row count."""
    name = LAYOUT["files"]["manifest"]
    files = []
    for path in sorted(p for p in out.rglob("*") if p.is_file() and p.name != name):
        rows = pq.ParquetFile(path).metadata.num_rows if path.suffix == ".parquet" else None
        files.append({"path": path.relative_to(out).as_posix(), "size": path.stat().st_size,
                      "sha256": sha256_file(path), "rows": rows})
    manifest = {
        "format_version": LAYOUT["format_version"], "version": version, "generator_version": GENERATOR_VERSION,
        "config_digest": "0" * 64, "seeds": {"base": seed},
        "episodes_per_class": {"train": train_per_class, "test": test_per_class},
        "public": False, "counts": {"snapshots": snapshots}, "files": files,
    }
    (out / name).write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
