"""Gradient-boosted trees as plain arrays: exported from scikit-learn, saved as ``.npz``, predicted with numpy.

A fitted ``HistGradientBoostingClassifier`` becomes a :class:`Forest`: its trees' nodes
concatenated into flat arrays (split feature, threshold, where a missing value goes, children,
leaf value), the roots of the trees in the order scikit-learn adds them (iteration by
iteration, one tree per class), and the baseline raw score of each class. Saved with
``np.savez`` and read back with ``np.load(allow_pickle=False)``, so loading a shipped or
downloaded model file runs no code (a pickled or joblib-dumped estimator would). Predicting
needs numpy only: every tree is walked for a block of rows at once, one tree level per step.

The export reads two private attributes of the fitted estimator (``_predictors`` and
``_baseline_prediction``, stable since scikit-learn 0.21); a test checks the forest's
probabilities against scikit-learn's own, so a change there is caught.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hint_eval.api import ModelLoadError

FORMAT_VERSION = 1
ARRAYS: tuple[str, ...] = ("feature", "threshold", "missing_left", "children", "value", "roots", "baseline")
ROWS_PER_BLOCK = 2048  # rows walked together: (rows x trees) int32 node indices stay within a few MB


@dataclass(frozen=True)
class Forest:
    """Trees of a multiclass gradient-boosted model as flat arrays (see the module docstring).

    ``children`` is (N, 2): left, right; a leaf's children are itself, so walking on from a leaf
    stays there. ``roots`` (T,) lists trees iteration by iteration (tree ``i`` adds to class
    ``i % n_classes``); ``baseline`` (K,) is the raw score before any tree.
    """

    feature: np.ndarray
    threshold: np.ndarray
    missing_left: np.ndarray
    children: np.ndarray
    value: np.ndarray
    roots: np.ndarray
    baseline: np.ndarray
    depth: int

    @property
    def n_classes(self) -> int:
        return int(self.baseline.shape[0])

    @property
    def n_iterations(self) -> int:
        return len(self.roots) // self.n_classes

    @property
    def n_nodes(self) -> int:
        return int(self.feature.shape[0])

    def truncated(self, iterations: int) -> Forest:
        """The forest of the first ``iterations`` boosting iterations (what staged predictions score)."""
        keep = self.roots[: iterations * self.n_classes]
        end = int(self.roots[iterations * self.n_classes]) if iterations < self.n_iterations else self.n_nodes
        return Forest(self.feature[:end], self.threshold[:end], self.missing_left[:end], self.children[:end],
                      self.value[:end], keep, self.baseline, self.depth)

    def raw(self, x: np.ndarray) -> np.ndarray:
        """(n, K) raw scores of the rows of ``x`` (n, F); NaN (and, unlike scikit-learn, +-inf) is a missing value."""
        x = np.asarray(x, np.float64)
        x = np.where(np.isfinite(x), x, np.nan)
        out = np.empty((len(x), self.n_classes))
        for lo in range(0, len(x), ROWS_PER_BLOCK):
            out[lo : lo + ROWS_PER_BLOCK] = self._raw_block(x[lo : lo + ROWS_PER_BLOCK])
        return out

    def _raw_block(self, x: np.ndarray) -> np.ndarray:
        n, n_features = x.shape
        # Two copies of the rows, a missing value read as -inf in the first and +inf in the second: a node whose
        # missing values go left reads the first, so "x <= threshold" alone decides every row.
        both = np.concatenate([np.where(np.isnan(x), -np.inf, x), np.where(np.isnan(x), np.inf, x)], axis=1).ravel()
        column = np.where(self.missing_left, self.feature, self.feature + n_features).astype(np.int32)
        node = np.broadcast_to(self.roots, (n, len(self.roots))).copy()
        row = (np.arange(n, dtype=np.int32) * np.int32(2 * n_features))[:, None]
        children = self.children.ravel()
        for _ in range(self.depth):
            right = both[row + column[node]] > self.threshold[node]
            node = children[2 * node + right]
        leaves = self.value[node].reshape(n, self.n_iterations, self.n_classes)
        return self.baseline + leaves.sum(axis=1)

    def predict_proba(self, x: np.ndarray) -> np.ndarray:
        """(n, K) class probabilities (softmax of :meth:`raw`)."""
        raw = self.raw(x)
        raw -= raw.max(axis=1, keepdims=True)
        p = np.exp(raw)
        return p / p.sum(axis=1, keepdims=True)

    # ---- files ----------------------------------------------------------------------------------------------------
    def save(self, path: Path) -> None:
        """Write the arrays to ``path`` (``.npz``, temporary name then rename)."""
        import io

        from schemas.kit.atomic import write_bytes_atomically

        buf = io.BytesIO()
        np.savez_compressed(buf, format_version=np.array(FORMAT_VERSION), depth=np.array(self.depth),
                            **{k: getattr(self, k) for k in ARRAYS})
        write_bytes_atomically(path, buf.getvalue())

    @classmethod
    def load(cls, path: Path) -> Forest:
        """Read a forest written by :meth:`save`; refuse anything else without running code from the file."""
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in (*ARRAYS, "format_version", "depth")}
        except (OSError, ValueError, KeyError, EOFError) as exc:
            raise ModelLoadError(f"{path} is not a readable forest file ({type(exc).__name__}: {exc}); expected the "
                                 "trees.npz that the hgb model's save() writes. Retrain with 'hint-eval train "
                                 "--models hgb'.") from None
        found = int(arrays.pop("format_version"))
        if found != FORMAT_VERSION:
            raise ModelLoadError(f"{path} is a forest of format {found}, this toolkit reads "
                                 f"format {FORMAT_VERSION}. Retrain with 'hint-eval train --models hgb'.")
        forest = cls(depth=int(arrays.pop("depth")), **arrays)
        forest.check(path)
        return forest

    def check(self, source: Any) -> None:
        """Raise :class:`ModelLoadError` if the arrays do not form a forest (indices in range, shapes agree)."""
        n = self.n_nodes
        problems = []
        if self.children.shape != (n, 2) or any(len(getattr(self, k)) != n for k in ("threshold", "missing_left",
                                                                                     "value")):
            problems.append("node arrays of different lengths")
        elif n and (self.children.min() < 0 or self.children.max() >= n or self.roots.min() < 0
                    or self.roots.max() >= n or self.feature.min() < 0):
            problems.append("a node index out of range")
        if self.n_classes < 2 or len(self.roots) % self.n_classes:
            problems.append(f"{len(self.roots)} trees for {self.n_classes} classes")
        if problems:
            raise ModelLoadError(f"{source} is not a valid forest ({'; '.join(problems)}). Retrain with "
                                 "'hint-eval train --models hgb'.")


def export_forest(estimator: Any) -> Forest:
    """The :class:`Forest` of a fitted multiclass ``HistGradientBoostingClassifier`` (numerical features only)."""
    trees = [tree for iteration in estimator._predictors for tree in iteration]
    baseline = np.asarray(estimator._baseline_prediction, np.float64).reshape(-1)
    if len(baseline) < 3:
        raise ValueError(f"expected a multiclass model (one tree per class and iteration), got {len(baseline)} "
                         "raw score(s) per row")
    features, thresholds, missing, children, values, roots = [], [], [], [], [], []
    offset, depth = 0, 0
    for tree in trees:
        nodes = tree.nodes
        if nodes["is_categorical"].any():
            raise ValueError("categorical splits are not supported by the forest export")
        leaf = nodes["is_leaf"].astype(bool)
        own = np.arange(len(nodes), dtype=np.int64) + offset
        left = np.where(leaf, own, nodes["left"].astype(np.int64) + offset)
        right = np.where(leaf, own, nodes["right"].astype(np.int64) + offset)
        features.append(np.where(leaf, 0, nodes["feature_idx"]))
        # a split of missing from present values has threshold +inf: the largest float keeps "+inf > threshold"
        # (a missing value, see Forest.raw) true there, and every finite value goes left as in scikit-learn
        thresholds.append(np.where(leaf, np.inf, np.minimum(nodes["num_threshold"], np.finfo(np.float64).max)))
        missing.append(nodes["missing_go_to_left"].astype(bool))
        children.append(np.stack([left, right], axis=1))
        values.append(np.where(leaf, nodes["value"], 0.0))
        roots.append(offset)
        depth = max(depth, int(nodes["depth"].max()))
        offset += len(nodes)
    return Forest(feature=np.concatenate(features).astype(np.int32), threshold=np.concatenate(thresholds),
                  missing_left=np.concatenate(missing), children=np.concatenate(children).astype(np.int32),
                  value=np.concatenate(values), roots=np.array(roots, np.int32), baseline=baseline, depth=depth)
