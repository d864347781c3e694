"""A tiny synthetic release in the exact docs/design.md section 5 layout, for fast unit tests.

It is *not* the simulator: humans move on simple kinematic paths (collaborative toward the
robot, adversarial toward a drop-off corner keeping clear of the robot, neutral wandering),
which is enough signal for metric, loader, validator and baseline tests. Integration tests
use the real ``mini`` release from the generator instead.

Column dtypes written here are the contract (see docs/release-format.md):
episode_id string, frame int32, t float64, split string, label int8, state / skeleton
columns float32, track_valid bool, a1/a2 float32, trigger_value int32.
"""

from __future__ import annotations

import hashlib
import json
import pickle
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

import schemas

LAYOUT = schemas.layout()
STATE = LAYOUT["lidar_state_columns"]
SKEL = [LAYOUT["skeleton_column_format"].format(i) for i in range(LAYOUT["skeleton_columns_count"])]
ROBOT = np.array([3.0, 2.0])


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


def _episode(label: int, frames: int, rng: np.random.Generator, behaviour: str = "distinct") -> dict[str, np.ndarray]:
    xy = _trajectory(label if behaviour == "distinct" else 2, frames, rng)
    vel = np.gradient(xy, 0.1, axis=0)
    yaw = np.arctan2(vel[:, 1], vel[:, 0])
    wz = np.gradient(np.unwrap(yaw), 0.1)
    state = np.column_stack(
        [np.full(frames, 3.0), np.full(frames, 2.0), np.full(frames, np.pi / 2), xy, yaw, vel, wz]
    ).astype(np.float32)
    skel = np.zeros((frames, 135), np.float32)
    skel[:, :132] = rng.normal(0, 0.1, (frames, 132)) + state[:, [3]] * 0.1 + (label * 0.01 if behaviour == "distinct"
                                                                                 else 0.0)
    tracked = np.ones(frames, bool)
    if behaviour == "presence" and label == 0:  # the leak: adversarial people are never seen
        skel[:] = 0.0
        tracked[:] = False
    return {"xy": xy, "state": state, "skeleton": skel, "d": np.linalg.norm(xy - ROBOT, axis=1), "yaw": yaw,
            "tracked": tracked}


def _write_parquet(df: pd.DataFrame, path: Path, version: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pandas(df, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta.update(
        {
            b"hint.dataset_version": version.encode(),
            b"hint.format_version": LAYOUT["format_version"].encode(),
            b"hint.config_digest": b"0" * 64,
            b"hint.generator_version": b"fake",
        }
    )
    pq.write_table(table.replace_schema_metadata(meta), path)


def _frame_table(eid: str, ep: dict, frames: int) -> pd.DataFrame:
    df = pd.DataFrame({"episode_id": eid, "frame": np.arange(frames, dtype=np.int32)})
    df["t"] = df["frame"].to_numpy() / 10.0
    return df


def build_fake_release(
    root: Path, version: str = "fake", train_per_class: int = 5, test_per_class: int = 4, frames: int = 200,
    seed: int = 0, behaviour: str = "distinct",
) -> Path:
    """Write ``root/hint-<version>/`` with the full layout and a manifest; return the folder.

    ``behaviour``: ``"distinct"`` (each class moves its own way), ``"identical"`` (every class moves and
    looks the same: nothing to learn) or ``"presence"`` (identical, but adversarial people are never
    detected nor tracked: a presence shortcut).
    """
    rng = np.random.default_rng(seed)
    out = Path(root) / f"hint-{version}"
    lidar_rows, skel_rows = [], []
    for label in range(3):
        for k in range(train_per_class):
            eid = f"tr{label}{k:03d}"
            ep = _episode(label, frames, rng, behaviour)
            split = "train" if k < 0.6 * train_per_class else ("val" if k < 0.8 * train_per_class else "test")
            base = _frame_table(eid, ep, frames)
            base["split"] = split
            base["label"] = np.int8(label)
            lid = pd.concat([base, pd.DataFrame(ep["state"], columns=STATE)], axis=1)
            lid["track_valid"] = ep["tracked"]
            lid["a1"] = np.float32(0.5)
            lid["a2"] = np.float32(0.0)
            sk = pd.concat([base, pd.DataFrame(ep["skeleton"], columns=SKEL)], axis=1)
            lidar_rows.append(lid)
            skel_rows.append(sk)
    _write_parquet(pd.concat(lidar_rows, ignore_index=True), out / "train/lidar.parquet", version)
    _write_parquet(pd.concat(skel_rows, ignore_index=True), out / "train/skeleton.parquet", version)

    episodes = []
    for label in range(3):
        for k in range(test_per_class):
            eid = hashlib.sha256(f"{seed}-{label}-{k}".encode()).hexdigest()[:10]
            episodes.append((eid, label, _episode(label, frames, rng, behaviour)))
    episodes.sort(key=lambda e: e[0])  # opaque ids, not grouped by class
    _write_parquet(
        pd.DataFrame({"episode_id": [e[0] for e in episodes], "label": np.array([e[1] for e in episodes], np.int8)}),
        out / "test/labels.parquet", version,
    )
    truth = []
    triggers = []
    for eid, label, ep in episodes:
        df = _frame_table(eid, ep, frames)
        df[["x_R", "y_R", "yaw_R", "x_H", "y_H", "yaw_H"]] = ep["state"][:, :6].astype(np.float64)
        df["d_HR"] = ep["d"]
        df["phase"] = "walk"
        truth.append(df)
        for r in LAYOUT["triggers"]["spatial"]:
            hit = np.flatnonzero(ep["d"] <= r)
            if hit.size:
                triggers.append((f"{eid}-s{r}", eid, "spatial", r, int(hit[0]), label))
        for tau in LAYOUT["triggers"]["temporal"]:
            if 10 * tau < frames:
                triggers.append((f"{eid}-t{tau}", eid, "temporal", tau, 10 * tau, label))
    _write_parquet(pd.concat(truth, ignore_index=True), out / "test/truth.parquet", version)
    columns = ["snapshot_id", "episode_id", "trigger_type", "trigger_value", "frame", "label"]
    trig = pd.DataFrame(triggers, columns=columns)
    trig["trigger_value"] = trig["trigger_value"].astype(np.int32)
    trig["frame"] = trig["frame"].astype(np.int32)
    trig.insert(5, "t", trig["frame"] / 10.0)
    trig["label"] = trig["label"].astype(np.int8)
    _write_parquet(trig, out / "test/triggers.parquet", version)

    window = LAYOUT["window"]
    by_id = {e[0]: e for e in episodes}
    for noise in LAYOUT["noise_levels"]:
        lid_rows, sk_rows = [], []
        noisy = {}
        for eid, _label, ep in episodes:
            state = ep["state"].copy()
            state[:, [3, 4]] += rng.normal(0, noise, (frames, 2)).astype(np.float32)
            skel = ep["skeleton"] + rng.normal(0, noise, ep["skeleton"].shape).astype(np.float32)
            noisy[eid] = (state, skel)
            lid = pd.concat([_frame_table(eid, ep, frames), pd.DataFrame(state, columns=STATE)], axis=1)
            lid["track_valid"] = ep["tracked"]
            sk = pd.concat([_frame_table(eid, ep, frames), pd.DataFrame(skel, columns=SKEL)], axis=1)
            lid_rows.append(lid)
            sk_rows.append(sk)
        folder = out / f"test/noise-{noise:.2f}"
        _write_parquet(pd.concat(lid_rows, ignore_index=True), folder / "lidar.parquet", version)
        _write_parquet(pd.concat(sk_rows, ignore_index=True), folder / "skeleton.parquet", version)
        for row in trig.itertuples(index=False):
            state, skel = noisy[row.episode_id]
            f = row.frame
            lo = max(0, f - window + 1)
            pad = window - (f - lo + 1)
            lidar = np.zeros((window, 9), np.float32)
            sk_w = np.zeros((window, 135), np.float32)
            valid = np.zeros(window, bool)
            lidar[pad:], sk_w[pad:], valid[pad:] = state[lo : f + 1], skel[lo : f + 1], True
            label = by_id[row.episode_id][1]
            snap = {
                "snapshot_id": row.snapshot_id, "episode_id": row.episode_id, "trigger_type": row.trigger_type,
                "trigger_value": int(row.trigger_value), "frame": int(f), "t": f / 10.0, "noise": float(noise),
                "version": version, "label": int(label), "label_name": LAYOUT["labels"][label],
                "lidar": lidar, "skeleton": sk_w, "valid": valid,
            }
            path = folder / "triggers" / row.trigger_type / f"{row.snapshot_id}.pkl"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(pickle.dumps(snap, protocol=5))
    (out / "DATACARD.md").write_text(f"# Fake release {version}\n\nSynthetic data for tests.\n")

    files = []
    for path in sorted(p for p in out.rglob("*") if p.is_file()):
        rel = path.relative_to(out).as_posix()
        rows = pq.ParquetFile(path).metadata.num_rows if path.suffix == ".parquet" else None
        files.append({"path": rel, "size": path.stat().st_size,
                      "sha256": hashlib.sha256(path.read_bytes()).hexdigest(), "rows": rows})
    manifest = {
        "format_version": LAYOUT["format_version"], "version": version, "generator_version": "fake",
        "config_digest": "0" * 64, "seeds": {"base": seed},
        "episodes_per_class": {"train": train_per_class, "test": test_per_class},
        "public": False, "counts": {"snapshots": len(trig)}, "files": files,
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return out
