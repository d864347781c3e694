"""The policy fingerprint on ground truth: can kinematics tell the class before anyone commits?

A sanity check of the 3.0 world (docs/dataset.md, "The 3.0 world"), not the audit's commitment
probe (which the audit will own): it simulates ``--per-class`` episodes per class of each world with
its shipped policies (seeds ``700_000_000 + 1000 * seed + k``, far from every release and
evaluation seed; the test split is never read), cuts the 30-frame ground-truth windows that end at
a trigger frame (the release's spatial triggers from ``d_HR``, the temporal ones at 1-9 s) strictly
before the episode's commitment frame, and fits scikit-learn's HistGradientBoosting (the audit's
settings) on position, speed and turn-rate summaries of each window, scored by 5-fold
cross-validation grouped by episode. Chance is 1/3; the issue's gate for 3.0 is 38 %. 2.0 runs
beside it as the control: its commitment frame is the frame after its last shared via point, and
its three per-class networks leave a fingerprint there (the study measured 58 % from speed and turn
rate alone), so the probe can find one where there is one.

Usage: ``python bench/fingerprint_3_0.py [--worlds 3.0 2.0] [--per-class 300] [--seed 0]``
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

SEED_BASE = 700_000_000
WINDOW = 30
CHUNK = 150
SECONDS = 15.0  # 3.0 commits by 12 s; nothing after matters here


def record(world: str, per_class: int, seed: int):
    """Ground-truth episodes of ``world`` with its shipped policies, ``per_class`` per class."""
    from generator.config import load_world
    from generator.episodes import EpisodeBatch
    from generator.release.build.simulate import preload_policies, shipped_recorder

    config = load_world(world, overrides={"episode": {"duration_s": SECONDS}})
    preload_policies(world)
    labels = np.repeat(np.arange(3), per_class).astype(np.int8)
    seeds = SEED_BASE + 1000 * seed + np.arange(3 * per_class, dtype=np.int64)
    parts = [shipped_recorder(labels[lo:lo + CHUNK], seeds[lo:lo + CHUNK], config=config, world=world)
             for lo in range(0, len(labels), CHUNK)]
    return EpisodeBatch.concatenate(parts)


def windows(batch, spatial: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Features, labels and episode groups of every trigger window that ends before the commitment frame."""
    d = batch.distance_to_robot()
    rows, labels, groups = [], [], []
    for e in range(batch.n_episodes):
        commit = int(batch.commit_frame[e])
        if commit < 0:
            commit = batch.n_frames
        frames = [int(np.flatnonzero(d[e] <= r)[0]) for r in spatial if (d[e] <= r).any()]
        frames += [round(tau * batch.rate_hz) for tau in (1, 3, 5, 7, 9)]
        for f in frames:
            if f >= commit:
                continue
            lo = max(0, f - WINDOW + 1)
            speed, omega = batch.human_speed[e, lo:f + 1], batch.human_omega[e, lo:f + 1]
            xy = batch.human_xy[e, lo:f + 1]
            rows.append([speed.mean(), speed.std(), speed.min(), speed.max(), speed[-1],
                         omega.mean(), omega.std(), np.abs(omega).mean(), omega[-1],
                         *xy[-1], *xy.mean(0), *(xy[-1] - xy[0]), d[e, f], f - lo + 1])
            labels.append(int(batch.labels[e]))
            groups.append(e)
    return np.array(rows), np.array(labels), np.array(groups)


def probe(x: np.ndarray, y: np.ndarray, groups: np.ndarray, seed: int) -> tuple[float, float, float]:
    """Grouped 5-fold accuracy of the audit's HistGradientBoosting settings, with a 95 % episode bootstrap."""
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.model_selection import GroupKFold

    correct = np.zeros(len(y), bool)
    for train, test in GroupKFold(n_splits=5).split(x, y, groups):
        model = HistGradientBoostingClassifier(max_iter=100, max_leaf_nodes=15, min_samples_leaf=10,
                                               l2_regularization=1.0, early_stopping=False, random_state=seed)
        correct[test] = model.fit(x[train], y[train]).predict(x[test]) == y[test]
    episodes = np.unique(groups)
    hits = np.bincount(groups, correct, minlength=groups.max() + 1)[episodes]
    count = np.bincount(groups, minlength=groups.max() + 1)[episodes]
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(episodes), size=(1000, len(episodes)))
    boot = hits[draws].sum(1) / count[draws].sum(1)
    return float(correct.mean()), float(np.quantile(boot, 0.025)), float(np.quantile(boot, 0.975))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worlds", nargs="+", default=["3.0", "2.0"])
    parser.add_argument("--per-class", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    from generator.release.versions import preset

    spatial = {"3.0": preset("3.0").spatial_triggers, "2.0": preset("2.0").spatial_triggers}
    print("| world | episodes | windows before commitment | per class | commitment s p10 / p50 / p90 | "
          "probe accuracy [95 %] | simulate s |")
    print("|---|---|---|---|---|---|---|")
    for world in args.worlds:
        t0 = time.perf_counter()
        batch = record(world, args.per_class, args.seed)
        sim_s = time.perf_counter() - t0
        x, y, groups = windows(batch, spatial.get(world, (1, 2, 3, 4, 5)))
        acc, lo, hi = probe(x, y, groups, args.seed)
        commit = batch.commit_frame[batch.commit_frame >= 0] / batch.rate_hz
        q = np.quantile(commit, [0.1, 0.5, 0.9])
        per = "/".join(str(int((y == k).sum())) for k in range(3))
        print(f"| {world} | {batch.n_episodes} | {len(y)} | {per} | {q[0]:.1f} / {q[1]:.1f} / {q[2]:.1f} | "
              f"{100 * acc:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}] | {sim_s:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
