"""The metrics of docs/design.md section 7 as vectorized numpy functions.

Classification metrics are computed from confusion matrices with any leading batch shape
(``(..., 3, 3)``, rows true, columns predicted), so the same code gives the point estimate
and every bootstrap resample at once. Macro averages run over the classes that occur in the
ground truth (scikit-learn's ``labels=`` those classes, ``zero_division=0``). MTCP works on a
dense ``(episodes, frames)`` matrix of correct predictions; the stable-wrong lock and the
commitment work on the dense matrix of predicted classes (-1 where a frame has no row), and ECE
is a sum of per-bin gaps, so every metric here is a function of per-episode sums. The decision
metrics of issue 22 follow: the confident commitment (:func:`commitment` with a confidence
matrix and a threshold), the decision cost over alpha (:func:`decision_cost`, :func:`cost_area`)
and the per-episode hard outcome (:func:`hard_correct`).
"""

from __future__ import annotations

import numpy as np

STABLE_RUN = 5  # consecutive correct frames that make a prediction "stable" (docs/design.md section 7)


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


# ---- early-recognition metrics (docs/design.md section 7, "Early-recognition metrics") -------------------------------
ECE_BINS = 15  # equal-width bins of the top probability over [0, 1]
COMMIT_HORIZON_S = 10.0  # a model that has not committed by then commits at frame 10 s x rate
COMMIT_RUN = 5  # the commit frame's prediction equals those of the 4 frames before it
COMMIT_TAUS = (0.5, 0.7, 0.9)  # confidence thresholds of the confident commitment (docs/evaluation.md)
COST_ALPHAS = (0.001, 0.01, 0.1)  # prices of one second of delay, in misclassifications (avg_cost)
AUC_TYPES = ("spatial", "temporal")  # the trigger types with a curve (accuracy_auc, hard_accuracy)


def equal_run_start(pred: np.ndarray, run: int = STABLE_RUN) -> np.ndarray:
    """For a dense ``(episodes, frames)`` prediction matrix (-1 = no prediction / past the episode end), the first
    frame >= f that starts ``run`` consecutive equal predictions.

    Returns ``(episodes, frames + 1)`` int64; the matrix width means no such run. A run never
    covers a -1, so it lies inside the episode and inside the submitted frames.
    """
    n_ep, width = pred.shape
    same = np.zeros((n_ep, width), bool)
    same[:, :-1] = (pred[:, :-1] == pred[:, 1:]) & (pred[:, :-1] >= 0)
    if run == 1:
        return next_stable_start(pred >= 0, 1)
    # frame s starts `run` equal predictions when s .. s + run - 2 each equal their successor
    return next_stable_start(same, run - 1)


def first_lock(pred: np.ndarray, code: np.ndarray, start: np.ndarray, run: int = STABLE_RUN
               ) -> tuple[np.ndarray, np.ndarray]:
    """Class of each snapshot's first run of ``run`` equal predictions at or after its trigger frame ``start``.

    Returns ``(locked_class, locked)``: the class (-1 where there is no such run inside the
    episode) and whether there is one.
    """
    nxt = equal_run_start(pred, run)[code, start]
    locked = nxt < pred.shape[1]
    cls = np.where(locked, pred[code, np.minimum(nxt, pred.shape[1] - 1)], -1)
    return cls.astype(np.int64), locked


def stable_wrong(pred: np.ndarray, code: np.ndarray, start: np.ndarray, label: np.ndarray,
                 run: int = STABLE_RUN) -> np.ndarray:
    """True where a snapshot's first run of ``run`` equal predictions from its trigger frame is of a wrong class.

    A snapshot with no such run inside its episode is not locked, hence False.
    """
    cls, locked = first_lock(pred, code, start, run)
    return locked & (cls != np.asarray(label, np.int64))


def normalized_area(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Trapezoidal area under ``y`` against ``x`` divided by the span of ``x``, over the last axis.

    ``x`` (n,) ascending; ``y`` (..., n) with NaN where a point is missing (left out). The area
    sum_i (x_(i+1) - x_i) (y_i + y_(i+1)) / 2 over the kept points is divided by
    (x_last - x_first), so a flat curve's area is its level; NaN where fewer than two points are
    kept (no span to normalise by).
    """
    v = np.asarray(x, np.float64)
    a = np.asarray(y, np.float64)
    shape = a.shape[:-1]
    area = np.zeros(shape)
    first = np.full(shape, np.nan)
    prev_v = np.full(shape, np.nan)
    prev_a = np.full(shape, np.nan)
    for i in range(v.size):
        ok = np.isfinite(a[..., i])
        step = ok & np.isfinite(prev_v)
        area += np.where(step, (v[i] - prev_v) * (prev_a + a[..., i]) / 2.0, 0.0)
        first = np.where(ok & np.isnan(first), v[i], first)
        prev_v = np.where(ok, v[i], prev_v)
        prev_a = np.where(ok, a[..., i], prev_a)
    span = prev_v - first
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(span > 0, area / span, np.nan)


def accuracy_auc(values: np.ndarray, accuracy: np.ndarray) -> np.ndarray:
    """Normalized trapezoidal area under accuracy against trigger value, over the last axis.

    ``values`` (n,) ascending; ``accuracy`` (..., n) with NaN where a value has no snapshot
    (that value is left out, as docs/design.md says: only values with at least one snapshot). The
    area sum_i (v_(i+1) - v_i) (a_i + a_(i+1)) / 2 over the kept values is divided by
    (v_last - v_first); NaN where fewer than two values are kept (no span to normalise by).
    """
    return normalized_area(values, accuracy)


def top_probability(proba: np.ndarray) -> np.ndarray:
    """The largest of the three probabilities of each row (the confidence of the argmax prediction)."""
    return np.max(proba, axis=-1)


def ece_bin(confidence: np.ndarray, bins: int = ECE_BINS) -> np.ndarray:
    """Index of the equal-width bin of each confidence: bin k holds (k/bins, (k+1)/bins], bin 0 also holds 0.

    The edges are ``numpy.linspace(0, 1, bins + 1)`` and a value on an edge goes to the lower
    bin, as in scikit-learn's ``calibration_curve(strategy="uniform")``.
    """
    edges = np.linspace(0.0, 1.0, bins + 1)
    return np.searchsorted(edges[1:-1], confidence, side="left").astype(np.int64)


def calibration_gaps(confidence: np.ndarray, correct: np.ndarray, bins: int = ECE_BINS) -> np.ndarray:
    """``(N, bins)``: per row, (correct - confidence) in the row's bin and 0 elsewhere.

    Summed over rows, column k is n_k (accuracy_k - mean confidence_k), so ECE is
    sum_k |column sum k| / N: a function of sums, which the clustered bootstrap needs.
    """
    out = np.zeros((np.size(confidence), bins))
    out[np.arange(np.size(confidence)), ece_bin(confidence, bins)] = np.asarray(correct, np.float64) - confidence
    return out


def ece_from_sums(gap_sums: np.ndarray, n: np.ndarray) -> np.ndarray:
    """ECE from summed :func:`calibration_gaps` ``(..., bins)`` and counts ``(...)``: sum_k |gap_k| / n."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(n > 0, np.abs(gap_sums).sum(axis=-1) / n, np.nan)


def ece(confidence: np.ndarray, correct: np.ndarray, bins: int = ECE_BINS) -> float:
    """Expected calibration error: sum over bins of |accuracy(bin) - mean confidence(bin)| n(bin) / n."""
    gaps = calibration_gaps(confidence, correct, bins).sum(axis=0)
    return float(ece_from_sums(gaps, np.asarray(float(np.size(confidence)))))


def reliability(confidence: np.ndarray, correct: np.ndarray, bins: int = ECE_BINS) -> dict[str, list]:
    """Per bin: lower and upper edge, count, accuracy and mean confidence (None for empty bins)."""
    k = ece_bin(confidence, bins)
    count = np.bincount(k, minlength=bins)
    hits = np.bincount(k, weights=np.asarray(correct, np.float64), minlength=bins)
    conf = np.bincount(k, weights=confidence, minlength=bins)
    edges = np.linspace(0.0, 1.0, bins + 1)
    return {
        "low": edges[:-1].round(6).tolist(), "high": edges[1:].round(6).tolist(), "count": count.tolist(),
        "accuracy": [None if c == 0 else float(h / c) for h, c in zip(hits, count, strict=True)],
        "confidence": [None if c == 0 else float(s / c) for s, c in zip(conf, count, strict=True)],
    }


def commit_horizon(n_frames: np.ndarray, rate_hz: float = 10.0) -> np.ndarray:
    """The fallback commit frame of each episode: 10 s (frame 100 at 10 Hz), or the last frame if shorter."""
    return np.minimum(round(COMMIT_HORIZON_S * rate_hz), np.asarray(n_frames, np.int64) - 1)


def commitment(pred: np.ndarray, n_frames: np.ndarray, rate_hz: float = 10.0, run: int = COMMIT_RUN,
               confidence: np.ndarray | None = None, tau: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Commit frame and class of each episode (rows of a dense prediction matrix, -1 = no prediction).

    The model commits at the first frame f whose prediction equals those of the ``run - 1``
    frames before it; with no such frame before 10 s it commits at frame 10 s x rate (frame 100)
    with that frame's prediction. With ``confidence`` (the dense top-probability matrix) a frame
    counts toward the run only when its top probability is at least ``tau`` (TEASER's
    consistency and confidence; with ``tau`` <= 1/3 every frame qualifies, which is the plain rule).
    """
    horizon = commit_horizon(n_frames, rate_hz)
    width = int(horizon.max()) + 1 if horizon.size else 0  # frames after the horizon never decide a commit
    qualified = pred[:, :width]
    if confidence is not None:
        qualified = np.where(confidence[:, :width] >= tau, qualified, -1)
    start = equal_run_start(qualified, run)[:, 0]  # first run of `run` equal (qualified) predictions from frame 0
    frame = np.minimum(start + run - 1, horizon)
    cls = pred[np.arange(pred.shape[0]), frame]
    return frame.astype(np.int64), cls.astype(np.int64)


def earliness(commit_frame: np.ndarray, rate_hz: float = 10.0) -> np.ndarray:
    """1 - min(t, 10) / 10 of each commit, t = frame / rate in seconds."""
    t = np.asarray(commit_frame, np.float64) / rate_hz
    return 1.0 - np.minimum(t, COMMIT_HORIZON_S) / COMMIT_HORIZON_S


def harmonic_mean(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """2ab / (a + b); 0 where a + b = 0 (either being 0 gives 0, TEASER's convention); NaN propagates."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(a + b > 0, 2 * a * b / (a + b), np.where(np.isnan(a + b), np.nan, 0.0))


def prefix_complete(code: np.ndarray, frame: np.ndarray, n_frames: np.ndarray, last: np.ndarray) -> np.ndarray:
    """Per episode: True when every frame 0 .. ``last[e]`` of episode e has a row."""
    inside = frame <= np.asarray(last)[code]
    # rows are unique per (episode, frame), so a count of the rows in the prefix is enough
    present = np.bincount(code[inside], minlength=n_frames.size)
    return present == np.asarray(last) + 1


def delay_s(commit_frame: np.ndarray, rate_hz: float = 10.0) -> np.ndarray:
    """Seconds from the episode's start to each commit, t = frame / rate (at most 10 s: the horizon)."""
    return np.asarray(commit_frame, np.float64) / rate_hz


def decision_cost(error: np.ndarray, delay: np.ndarray, alphas: tuple[float, ...] = COST_ALPHAS) -> np.ndarray:
    """AvgCost at each alpha: the cheapest rule's error + alpha x mean delay.

    ``error`` and ``delay`` are ``(..., R)``: per commitment rule, the share of wrong commits and the
    mean commit delay in seconds. Returns ``(..., len(alphas))``: for each alpha,
    min over rules r of error_r + alpha delay_r (the model's best operating point at that price of
    delay; Renault et al. 2024 tune their trigger per alpha the same way). NaN propagates.
    """
    a = np.asarray(alphas, np.float64)
    cost = np.asarray(error, np.float64)[..., None, :] + a[:, None] * np.asarray(delay, np.float64)[..., None, :]
    return cost.min(axis=-1)


def cost_area(costs: np.ndarray, alphas: tuple[float, ...] = COST_ALPHAS) -> np.ndarray:
    """Normalized area under AvgCost against log10(alpha) over the sweep ``alphas`` (last axis of ``costs``).

    For the default sweep 0.001, 0.01, 0.1 it is (c(0.001) + 2 c(0.01) + c(0.1)) / 4.
    """
    return normalized_area(np.log10(np.asarray(alphas, np.float64)), costs)


def hard_correct(code: np.ndarray, correct: np.ndarray, n_episodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Per episode: whether it has a snapshot among the rows given, and whether every one of them is correct.

    The per-episode "hard" outcome of Rasouli and Kotseruba's PIE evaluation: an episode counts
    as right only when all its snapshots (``code`` its index, ``correct`` the outcome) are.
    """
    code = np.asarray(code, np.int64)
    n = np.bincount(code, minlength=n_episodes)
    wrong = np.bincount(code, weights=~np.asarray(correct, bool), minlength=n_episodes)
    return n > 0, (n > 0) & (wrong == 0)


def accuracy_auc_samples(code: np.ndarray, trigger_type: np.ndarray, trigger_value: np.ndarray,
                         correct: np.ndarray, n_episodes: int, counts: np.ndarray,
                         ) -> dict[str, tuple[float, np.ndarray, int]]:
    """accuracy_auc of each trigger type from per-snapshot outcomes: (point, resampled values, snapshots).

    ``code`` is each snapshot's episode index (< ``n_episodes``); ``counts`` a ``(B, n_episodes)``
    resample matrix shared by both trigger types (and, on the leaderboard, by every entry), so
    the curves, their areas and anything made of them move together in each resample.
    """
    out = {}
    for ttype in AUC_TYPES:
        sel = np.asarray(trigger_type) == ttype
        values, col = np.unique(np.asarray(trigger_value, np.float64)[sel], return_inverse=True)
        n_col = values.size
        index = np.asarray(code)[sel] * n_col + col
        size = n_episodes * n_col
        n_per = np.bincount(index, minlength=size).reshape(n_episodes, n_col).astype(np.float64)
        hits = np.bincount(index, weights=np.asarray(correct, np.float64)[sel], minlength=size)
        hits = hits.reshape(n_episodes, n_col)
        with np.errstate(divide="ignore", invalid="ignore"):
            acc = np.where(n_per.sum(0) > 0, hits.sum(0) / n_per.sum(0), np.nan)
            boot_n = counts @ n_per
            boot = np.where(boot_n > 0, (counts @ hits) / boot_n, np.nan)
        point = float(accuracy_auc(values, acc)) if n_col else np.nan
        samples = accuracy_auc(values, boot) if n_col and counts.shape[0] else np.zeros(0)
        out[ttype] = (point, samples, int(sel.sum()))
    return out


def hard_accuracy_samples(code: np.ndarray, correct: np.ndarray, n_episodes: int, counts: np.ndarray
                          ) -> tuple[float, np.ndarray, int]:
    """Per-episode hard accuracy from per-snapshot outcomes: (point, resampled values, episodes with a snapshot).

    An episode counts as right only when every one of its snapshots given here is correct
    (:func:`hard_correct`); episodes without a snapshot are left out.
    """
    has, hard = (x.astype(np.float64) for x in hard_correct(code, correct, n_episodes))
    n = float(has.sum())
    point = hard.sum() / n if n else np.nan
    with np.errstate(divide="ignore", invalid="ignore"):
        boot = (counts @ hard) / (counts @ has) if counts.shape[0] else np.zeros(0)
    return float(point), boot, int(n)
