"""The metrics of DESIGN.md section 7 as vectorized numpy functions.

Classification metrics are computed from confusion matrices with any leading batch shape
(``(..., 3, 3)``, rows true, columns predicted), so the same code gives the point estimate
and every bootstrap resample at once. Macro averages run over the classes that occur in the
ground truth (scikit-learn's ``labels=`` those classes, ``zero_division=0``). MTCP works on a
dense ``(episodes, frames)`` matrix of correct predictions.
"""

from __future__ import annotations

import numpy as np

STABLE_RUN = 5  # consecutive correct frames that make a prediction "stable" (DESIGN.md section 7)


def argmax_prediction(proba: np.ndarray) -> np.ndarray:
    """Predicted class of each row of ``proba`` (N, 3); ties go to the lower class index."""
    return np.argmax(proba, axis=-1).astype(np.int8)


def confusion(y_true: np.ndarray, y_pred: np.ndarray, n_classes: int = 3) -> np.ndarray:
    """Confusion matrix (rows true, columns predicted) of integer labels."""
    index = np.asarray(y_true, np.int64) * n_classes + np.asarray(y_pred, np.int64)
    return np.bincount(index, minlength=n_classes * n_classes).reshape(n_classes, n_classes)


def classification(conf: np.ndarray) -> dict[str, np.ndarray]:
    """Accuracy, macro precision / recall / F1 and per-class figures from confusion matrices ``(..., C, C)``.

    Per-class precision, recall and F1 are 0 where undefined (zero_division=0). The macro
    averages cover only classes with support > 0 in each matrix; a matrix with no samples
    gives NaN everywhere.
    """
    conf = np.asarray(conf, np.float64)
    tp = np.diagonal(conf, axis1=-2, axis2=-1)
    support = conf.sum(axis=-1)
    predicted = conf.sum(axis=-2)
    total = support.sum(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        precision = np.where(predicted > 0, tp / predicted, 0.0)
        recall = np.where(support > 0, tp / support, 0.0)
        denom = support + predicted  # 2tp + fp + fn
        f1 = np.where(denom > 0, 2 * tp / denom, 0.0)
        present = support > 0
        n_present = present.sum(axis=-1)

        def macro(values: np.ndarray) -> np.ndarray:
            return np.where(n_present > 0, (values * present).sum(axis=-1) / n_present, np.nan)

        accuracy = np.where(total > 0, tp.sum(axis=-1) / total, np.nan)
        averaged = {"precision": macro(precision), "recall": macro(recall), "f1": macro(f1)}
    return {
        "accuracy": accuracy,
        **averaged,
        "support": support,
        "class_precision": precision,
        "class_recall": recall,
        "class_f1": f1,
    }


def dense(
    code: np.ndarray, frame: np.ndarray, values: np.ndarray, n_frames: np.ndarray, fill: float | int
) -> np.ndarray:
    """Scatter per-row ``values`` into an ``(episodes, max frames)`` matrix at ``[code, frame]``."""
    width = int(n_frames.max()) if n_frames.size else 0
    out = np.full((n_frames.size, width, *np.shape(values)[1:]), fill, dtype=np.asarray(values).dtype)
    out[code, frame] = values
    return out


def suffix_complete(code: np.ndarray, frame: np.ndarray, n_frames: np.ndarray) -> np.ndarray:
    """``(episodes, max frames + 1)`` bool: True at ``[e, f]`` when frames ``f .. F_e - 1`` of episode e have rows."""
    width = int(n_frames.max()) if n_frames.size else 0
    present = np.zeros((n_frames.size, width), bool)
    present[code, frame] = True
    present |= np.arange(width)[None, :] >= n_frames[:, None]  # frames past the end need no row
    gaps_from = np.cumsum((~present)[:, ::-1], axis=1)[:, ::-1]  # missing frames at f and after
    return np.concatenate([gaps_from == 0, np.ones((n_frames.size, 1), bool)], axis=1)


def next_stable_start(correct: np.ndarray, run: int = STABLE_RUN) -> np.ndarray:
    """For a dense ``(episodes, frames)`` correct matrix, the first frame >= f that starts ``run`` correct frames.

    Returns ``(episodes, frames + 1)`` int64; the value ``frames`` (the matrix width) means no such
    run. Frames past an episode's end must be False in ``correct`` so that a run lies inside it.
    """
    n_ep, width = correct.shape
    csum = np.zeros((n_ep, width + 1), np.int64)
    np.cumsum(correct, axis=1, out=csum[:, 1:])
    starts = np.zeros((n_ep, width), bool)
    if width >= run:
        starts[:, : width - run + 1] = (csum[:, run:] - csum[:, : width - run + 1]) == run
    index = np.where(starts, np.arange(width)[None, :], width)
    nxt = np.minimum.accumulate(index[:, ::-1], axis=1)[:, ::-1]
    return np.concatenate([nxt, np.full((n_ep, 1), width)], axis=1)


def time_to_correct(
    correct: np.ndarray, n_frames: np.ndarray, code: np.ndarray, start: np.ndarray, rate_hz: float = 10.0,
    run: int = STABLE_RUN,
) -> tuple[np.ndarray, np.ndarray]:
    """MTCP delay of each snapshot (episode ``code``, trigger frame ``start``) in seconds, and whether it was observed.

    The delay is ``(f - f0) / rate`` for the first frame f >= f0 that starts ``run`` consecutive
    correct predictions inside the episode; a snapshot with no such run is censored at the
    episode's end, ``(F - f0) / rate``, and marked not observed.
    """
    width = correct.shape[1]
    inside = np.arange(width)[None, :] < n_frames[:, None]
    nxt = next_stable_start(correct & inside, run)
    first = nxt[code, start]
    observed = first < width
    end = np.where(observed, first, n_frames[code])
    return (end - start) / rate_hz, observed


def flip_rate(
    pred: np.ndarray, n_frames: np.ndarray, code: np.ndarray, start: np.ndarray, rate_hz: float = 10.0
) -> np.ndarray:
    """Changes of the predicted class per second from each snapshot's trigger frame to its episode's end."""
    changes = np.zeros(pred.shape, np.int64)
    changes[:, 1:] = pred[:, 1:] != pred[:, :-1]
    csum = np.cumsum(changes, axis=1)
    last = n_frames[code] - 1
    count = csum[code, last] - csum[code, start]
    span = (last - start) / rate_hz
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(span > 0, count / span, 0.0)


def brier(proba: np.ndarray, label: np.ndarray) -> np.ndarray:
    """Multi-class Brier score of each row: sum over classes of (p - one_hot)^2."""
    onehot = np.eye(proba.shape[-1])[label]
    return ((proba - onehot) ** 2).sum(axis=-1)


def log_loss(proba: np.ndarray, label: np.ndarray, eps: float = 1e-15) -> np.ndarray:
    """Negative log probability of the true class of each row (clipped at ``eps``)."""
    p_true = np.take_along_axis(proba, label[:, None].astype(np.int64), axis=1)[:, 0]
    return -np.log(np.clip(p_true, eps, 1.0))
