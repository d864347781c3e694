"""How much each sensor channel says about intention: the calibration check of the 3.0 cues.

Records episodes of a world with its shipped policies once (cached), runs the sensors of a world
config on them, cuts the trigger snapshots with the audit's tracked-state rule, and fits the
audit's gradient-boosted probe (``generator.release.audit.probes.PROBE_SETTINGS``) on three views of
each 30-frame window, fit on training-split episodes and scored on validation-split episodes
(never the test split):

* ``lidar``: tracked motion summaries (valid share, position, heading, velocity, turn rate,
  distance, speed: mean, std, at the trigger, change);
* ``skeleton``: head cues read from the landmarks as a model would (head yaw relative to the
  bearing to the camera, head minus torso yaw, share of frames looking at the robot, face
  visibility);
* ``fusion``: both.

With ``--gaze-only`` every person's glance rate is drawn from a class picked at random,
independent of the episode's label and trajectory, and the probes predict that class: the
accuracy of the gaze channel alone, free of the policies' fingerprint in the trajectories.

The per-person glance rates are the ones the world drew (``EpisodeBatch.glance_rate_per_s``, 3.0);
where the episodes have none (2.0's policies), or with ``--means`` or ``--gaze-only``, they are drawn
here as docs/design.md section 13 says: Gamma with shape ``--shape`` and the class means
(adversarial, collaborative, neutral; default 0.15 0.8 0.3).

    PYTHONPATH=$PWD .venv/bin/python bench/cue_channels.py --world 3.0 --policies 3.0 --per-class 150 150
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import yaml

from generator.config import load_world
from generator.episodes import EpisodeBatch
from generator.release.audit.features import AuditEpisodes, cut_windows, tracked_snapshots
from generator.release.audit.head_cues import face_visibility, head_minus_torso, head_to_robot, looking_at_robot
from generator.release.audit.probes import PROBE_SETTINGS
from generator.release.versions import episode_seed
from generator.sensors import noise
from generator.sensors.gaze import glance_frames
from generator.sensors.pipeline import observe

DEFAULT_MEANS = (0.15, 0.8, 0.3)  # docs/design.md section 13
CELLS = ("spatial-5", "spatial-4", "spatial-3", "temporal-1", "temporal-3", "temporal-5")
REFERENCE = ("spatial-3", "temporal-5")


def record(policies_world: str, config: dict, split: str, per_class: int, base: int, cache: Path) -> EpisodeBatch:
    """The episodes of ``split`` (training seeds: 'train' k < per_class, 'val' the next ones), cached as npz."""
    path = cache / f"{policies_world}-{split}-{per_class}-{base}.npz"
    fields = [f.name for f in dataclasses.fields(EpisodeBatch) if f.name != "rate_hz"]
    if path.is_file():
        data = np.load(path)
        return EpisodeBatch(**{k: data[k] for k in fields if k in data.files}, rate_hz=10)
    from generator.release.build.simulate import shipped_recorder

    offset = 0 if split == "train" else 5000  # validation episodes: training seeds beyond the training ones
    labels = np.repeat([0, 1, 2], per_class)
    seeds = np.array([episode_seed(base, "train", int(lab), offset + k) for lab in range(3) for k in range(per_class)])
    parts = [shipped_recorder(labels[i:i + 50], seeds[i:i + 50], config=config, world=policies_world)
             for i in range(0, len(labels), 50)]
    batch = EpisodeBatch.concatenate(parts)
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, **{k: getattr(batch, k) for k in fields if getattr(batch, k, None) is not None})
    return batch


def draw_rates(classes: np.ndarray, seeds: np.ndarray, means: tuple[float, ...], shape: float) -> np.ndarray:
    """(E,) Gamma(shape, mean / shape) glance rates, one per person, from the person's seed."""
    return np.array([np.random.default_rng([int(s), 77]).gamma(shape, means[c] / shape)
                     for c, s in zip(classes, seeds, strict=True)])


def _summaries(series: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(N, 4F) mean, std, at the trigger, change from the first masked frame, over ``mask`` frames."""
    x = np.where(mask[..., None], series, np.nan)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # an empty window is meant to give NaN
        mean, std = np.nanmean(x, 1), np.nanstd(x, 1)
    last = np.where(mask[:, -1, None], series[:, -1], np.nan)
    first_i = np.argmax(mask, axis=1)
    first = np.where(mask.any(1)[:, None], series[np.arange(len(series)), first_i], np.nan)
    return np.column_stack([mean, std, last, last - first])


def lidar_features(w) -> np.ndarray:
    """Tracked motion summaries of each window (what the LiDAR says)."""
    lid = w.lidar.astype(np.float64)
    dist = np.hypot(lid[..., 3] - lid[..., 0], lid[..., 4] - lid[..., 1])
    speed = np.hypot(lid[..., 6], lid[..., 7])
    series = np.stack([lid[..., 3], lid[..., 4], np.cos(lid[..., 5]), np.sin(lid[..., 5]), lid[..., 6], lid[..., 7],
                       lid[..., 8], dist, speed], -1)
    n = np.maximum(w.valid.sum(1), 1)
    return np.column_stack([w.track.sum(1) / n, w.track[:, -1], _summaries(series, w.track)])


def head_series(skeleton: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, W, 6) per-frame head cues read from the landmarks (:mod:`generator.release.audit.head_cues`) and
    (N, W) looking-at-the-robot flags."""
    offset, turn = head_to_robot(skeleton), head_minus_torso(skeleton)
    looking = looking_at_robot(skeleton)
    series = np.stack([np.cos(offset), np.abs(offset), turn, np.abs(turn), face_visibility(skeleton),
                       looking.astype(float)], -1)
    return series, looking


def skeleton_features(w) -> np.ndarray:
    """Head-cue summaries of each window (what the camera says about the head)."""
    series, looking = head_series(w.skeleton)
    person = w.person
    looking = looking & person
    n = np.maximum(person.sum(1), 1)
    onsets = (looking[:, 1:] & ~looking[:, :-1]).sum(1)
    return np.column_stack([person.sum(1) / np.maximum(w.valid.sum(1), 1), looking.sum(1) / n,
                            looking[:, -10:].sum(1) / np.maximum(person[:, -10:].sum(1), 1), onsets,
                            _summaries(series, person)])


def windows(batch: EpisodeBatch, config: dict, rates: np.ndarray):
    """Sigma-0 observations of ``batch`` with glance rates ``rates``, cut at the tracked-state triggers.

    Returns the windows, the snapshots, and (N, W) the true glance frames of each window (the
    oracle: what a perfect reader of the head would know).
    """
    batch.glance_rate_per_s = rates
    obs = observe(batch, config, (0.0,))[0]
    e, t = batch.n_episodes, batch.n_frames
    eps = AuditEpisodes(lidar=obs.lidar, track_valid=obs.track_valid, skeleton=obs.skeleton,
                        present=np.ones((e, t), bool), label=batch.labels)
    snaps = tracked_snapshots(eps)
    w = cut_windows(eps, snaps)
    glance = glance_frames(rates, noise.uniforms(batch.seeds, noise.STREAMS["glances"], (2, t)).transpose(1, 0, 2),
                           config, batch.rate_hz)
    idx = snaps.frame[:, None] + np.arange(-w.valid.shape[1] + 1, 1)[None, :]
    return w, snaps, glance[snaps.episode[:, None], np.clip(idx, 0, None)] & w.valid


VIEWS = {
    "lidar": lambda w, g: lidar_features(w),
    "skeleton": lambda w, g: skeleton_features(w),
    "fusion": lambda w, g: np.column_stack([lidar_features(w), skeleton_features(w)]),
    "gaze oracle": lambda w, g: np.column_stack([g.sum(1), (g[:, 1:] & ~g[:, :-1]).sum(1) + g[:, 0], w.valid.sum(1)]),
}


def probe(train, val, y_train: np.ndarray, y_val: np.ndarray) -> dict[str, dict[str, float]]:
    """Accuracy per cell (and at the reference condition) of every view's probe."""
    from sklearn.ensemble import HistGradientBoostingClassifier

    (w_tr, s_tr, g_tr), (w_va, s_va, g_va) = train, val
    out = {}
    for name, view in VIEWS.items():
        model = HistGradientBoostingClassifier(random_state=0, **PROBE_SETTINGS)
        model.fit(view(w_tr, g_tr), y_train[s_tr.episode])
        right = model.predict(view(w_va, g_va)) == y_val[s_va.episode]
        cells = s_va.cell()
        out[name] = {c: float(right[cells == c].mean()) for c in CELLS}
        out[name]["ref"] = float(right[np.isin(cells, REFERENCE)].mean())
        out[name]["n5"] = int((cells == "spatial-5").sum())
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--world", default="3.0", help="world config of the sensors")
    ap.add_argument("--policies", default="3.0", help="world whose shipped policies and behaviour record the episodes")
    ap.add_argument("--per-class", type=int, nargs=2, default=(150, 60), metavar=("TRAIN", "VAL"))
    ap.add_argument("--base", type=int, default=3, help="base seed (training seeds of this base)")
    ap.add_argument("--means", type=float, nargs=3, default=None,
                    help="glance-rate means per class (default: the rates the world drew, else 0.15 0.8 0.3)")
    ap.add_argument("--shape", type=float, default=3.0)
    ap.add_argument("--gaze-only", action="store_true", help="rates from a random class; predict that class")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a config key of the sensors, e.g. sensors.camera.estimator.head_yaw_deg_per_m=3")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/hint-cue-channels"))
    args = ap.parse_args()

    overrides: dict = {}
    for item in args.set:
        key, value = item.split("=", 1)
        node = overrides
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = yaml.safe_load(value)
    config = load_world(args.world, overrides)
    record_config = load_world(args.policies)
    start = time.perf_counter()
    results = []
    for split, n in zip(("train", "val"), args.per_class, strict=True):
        batch = record(args.policies, record_config, split, n, args.base, args.cache)
        rng = np.random.default_rng(11 if split == "train" else 12)
        classes = rng.integers(0, 3, batch.n_episodes) if args.gaze_only else batch.labels.astype(int)
        own = getattr(batch, "glance_rate_per_s", None)
        if args.means is None and own is not None and np.any(own > 0) and not args.gaze_only:
            rates = own  # the rates the world drew (3.0)
        else:
            rates = draw_rates(classes, batch.seeds, tuple(args.means or DEFAULT_MEANS), args.shape)
        results.append((windows(batch, config, rates), classes))
    (train, y_tr), (val, y_va) = results
    scores = probe(train, val, y_tr, y_va)
    print(f"world {args.world}, policies {args.policies}, {args.per_class} episodes per class, "
          f"{'gaze only (random classes)' if args.gaze_only else 'labels'}, overrides {args.set or 'none'}; "
          f"{time.perf_counter() - start:.0f} s")
    print("| probe | " + " | ".join(CELLS) + " | ref |")
    print("|---|" + "---|" * (len(CELLS) + 1))
    for name, acc in scores.items():
        print(f"| {name} | " + " | ".join(f"{100 * acc[c]:.1f}" for c in CELLS) + f" | {100 * acc['ref']:.1f} |")
    print(f"(validation snapshots at 5 m: {scores['lidar']['n5']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
