"""Conformance checks for model plugins (``hint-eval check-model NAME``).

Each ``check_*`` function takes a :class:`CheckContext` and raises
:class:`hint_eval.errors.ModelCheckError` saying what was expected and what was found; the
test suite runs every check over every registered model (like scikit-learn's
``parametrize_with_checks``). The checks run on small synthetic episodes (or on the
validation split of a release) and need no network and no GPU.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hint_data.windows import Episodes, causal_windows
from hint_eval.api import Model, batch_keys, validate_model_class
from hint_eval.errors import ModelCheckError

ROBOT = np.array([3.0, 2.0])


def synthetic_episodes(per_class: int = 3, frames: int = 120, seed: int = 0) -> Episodes:
    """Small labelled episodes with a behaviour signal (toward the robot, toward a corner, wandering)."""
    rng = np.random.default_rng(seed)
    n = 3 * per_class
    lidar = np.zeros((n, frames, 9), np.float32)
    skeleton = np.zeros((n, frames, 135), np.float32)
    labels = np.repeat(np.arange(3), per_class)
    for e, label in enumerate(labels):
        pos = np.array([rng.uniform(0.8, 5.2), rng.uniform(8.0, 9.5)])
        goal = {0: np.array([rng.choice([0.8, 5.2]), 0.8]), 1: ROBOT + np.array([0.0, 0.8])}.get(int(label))
        heading = rng.uniform(-np.pi, np.pi)
        for f in range(frames):
            if goal is None:
                heading += rng.normal(0, 0.3)
                step = 0.08 * np.array([np.cos(heading), np.sin(heading)])
            else:
                delta = goal - pos
                step = 0.1 * delta / max(np.linalg.norm(delta), 0.1)
            pos = np.clip(pos + step + rng.normal(0, 0.01, 2), 0.3, [5.7, 9.7])
            vel = step * 10
            lidar[e, f] = [3.0, 2.0, np.pi / 2, *pos, np.arctan2(vel[1], vel[0]), *vel, 0.0]
            skeleton[e, f, :132] = rng.normal(0, 0.05, 132) + 0.1 * label + 0.02 * pos[1]
    present = np.ones((n, frames), bool)
    ids = np.array([f"syn{e:03d}" for e in range(n)])
    return Episodes(episode_id=ids, lidar=lidar, skeleton=skeleton, present=present, label=labels,
                    track_valid=present.copy())


@dataclass
class CheckContext:
    """What the checks share: the model class, a ready model, episodes to fit and to predict on."""

    cls: type[Model]
    model: Model
    train: Episodes
    val: Episodes
    probe: Episodes
    tmpdir: Path
    notes: list[str] = field(default_factory=list)

    @property
    def window(self) -> int:
        """The model's window: its instance's (weights may record their own), else its class's."""
        return int(getattr(self.model, "window", self.cls.window))

    def windows(self, episodes: Episodes, window: int | None = None) -> tuple[np.ndarray, np.ndarray, dict]:
        """All causal windows of ``episodes`` (one batch) for this model's modality."""
        keys = tuple(k for k in batch_keys(self.cls.modality) if k != "valid")
        e, f, batch = next(causal_windows(episodes, window or self.window, keys, batch_size=10**9))
        return e, f, batch


def _fail(check: str, expected: str, found: str, fix: str) -> None:
    raise ModelCheckError(f"check {check} failed: expected {expected}, found {found}. Fix: {fix}.")


def check_interface(ctx: CheckContext) -> None:
    """The class declares name, modality and window and implements every abstract method."""
    try:
        validate_model_class(ctx.cls)
    except TypeError as exc:
        _fail("check_interface", "a Model subclass with name, modality, window", str(exc), "see docs/adding-a-model.md")


def check_output_shape(ctx: CheckContext) -> None:
    """predict_proba returns (B, 3) finite probabilities in [0, 1] summing to 1 (1e-3)."""
    _, _, batch = ctx.windows(ctx.probe)
    p = np.asarray(ctx.model.predict_proba(batch))
    b = len(batch["valid"])
    if p.shape != (b, 3):
        _fail("check_output_shape", f"shape ({b}, 3)", f"shape {p.shape}",
              "return one row of 3 probabilities per window")
    if not np.isfinite(p).all() or (p < 0).any() or (p > 1).any():
        _fail("check_output_shape", "finite values in [0, 1]", f"min {np.nanmin(p)}, max {np.nanmax(p)}",
              "apply a softmax")
    worst = float(np.abs(p.sum(axis=1) - 1).max())
    if worst > 1e-3:
        _fail("check_output_shape", "rows summing to 1 within 1e-3", f"a row off by {worst:.2g}", "normalise rows")


def check_snapshot_window(ctx: CheckContext) -> None:
    """A 30-frame snapshot window and a window of exactly ``window`` frames give the same prediction."""
    _, _, long = ctx.windows(ctx.probe, max(30, ctx.window))
    _, _, exact = ctx.windows(ctx.probe, ctx.window)
    a, b = ctx.model.predict_proba(long), ctx.model.predict_proba(exact)
    if not np.allclose(a, b, atol=1e-5):
        _fail("check_snapshot_window", "the same output for a longer window (only the last `window` frames count)",
              f"max difference {np.abs(a - b).max():.3g}", "use hint_eval.api.last_frames(batch, window)")


def check_deterministic_predict(ctx: CheckContext) -> None:
    """Two calls on the same batch give the same probabilities."""
    _, _, batch = ctx.windows(ctx.probe)
    a, b = ctx.model.predict_proba(batch), ctx.model.predict_proba(batch)
    if not np.allclose(a, b, atol=1e-6):
        _fail("check_deterministic_predict", "identical outputs", f"max difference {np.abs(a - b).max():.3g}",
              "put the model in evaluation mode (no dropout) in predict_proba")


def check_batch_independence(ctx: CheckContext) -> None:
    """A window's prediction does not depend on the other windows of its batch."""
    _, _, batch = ctx.windows(ctx.probe)
    full = ctx.model.predict_proba(batch)
    idx = np.linspace(0, len(full) - 1, 7).astype(int)
    for i in idx:
        one = ctx.model.predict_proba({k: v[i : i + 1] for k, v in batch.items()})
        if not np.allclose(one[0], full[i], atol=1e-5):
            _fail("check_batch_independence", "the same output alone as inside a batch",
                  f"window {i}: {one[0]} vs {full[i]}", "do not normalise with batch statistics at prediction time")


def check_causality(ctx: CheckContext) -> None:
    """Changing the frames after ``t`` never changes the predictions at frames up to ``t``."""
    probe = ctx.probe
    t = probe.n_frames // 2
    _, f, batch = ctx.windows(probe)
    before = ctx.model.predict_proba(batch)
    rng = np.random.default_rng(1)
    changed = Episodes(
        episode_id=probe.episode_id, present=probe.present, label=probe.label, track_valid=probe.track_valid,
        lidar=None if probe.lidar is None else probe.lidar.copy(),
        skeleton=None if probe.skeleton is None else probe.skeleton.copy(),
    )
    for arr in (changed.lidar, changed.skeleton):
        if arr is not None:
            arr[:, t + 1 :] = rng.normal(0, 3, arr[:, t + 1 :].shape)
    _, _, batch2 = ctx.windows(changed)
    after = ctx.model.predict_proba(batch2)
    past = f <= t
    diff = float(np.abs(before[past] - after[past]).max())
    if diff > 1e-5:
        _fail("check_causality", f"predictions at frames <= {t} unchanged when frames > {t} change",
              f"a change of {diff:.3g}", "use only the window that ends at the predicted frame")


def check_front_padding(ctx: CheckContext) -> None:
    """Values on front padding (valid False) are ignored, and the first frames still get valid probabilities."""
    _, f, batch = ctx.windows(ctx.probe)
    early = f < ctx.window - 1
    if not early.any():
        return
    sub = {k: v[early].copy() for k, v in batch.items()}
    base = ctx.model.predict_proba(sub)
    for key in ("lidar", "skeleton"):
        if key in sub:
            sub[key][~sub["valid"]] = 7.0
    noisy = ctx.model.predict_proba(sub)
    if not np.isfinite(base).all():
        _fail("check_front_padding", "finite probabilities for windows with front padding", "NaN or inf",
              "mask padded frames with batch['valid']")
    diff = float(np.abs(base - noisy).max())
    if diff > 1e-5:
        _fail("check_front_padding", "padded frames (valid False) to be ignored", f"a change of {diff:.3g} when "
              "their values change", "multiply inputs by batch['valid'] or mask them")


def check_fit_seeded(ctx: CheckContext) -> None:
    """Two fits with the same seed on the same data give the same predictions."""
    _, _, batch = ctx.windows(ctx.probe)
    a = ctx.cls.for_checks().fit(ctx.train, ctx.val, seed=3).predict_proba(batch)
    b = ctx.cls.for_checks().fit(ctx.train, ctx.val, seed=3).predict_proba(batch)
    if not np.allclose(a, b, atol=1e-5):
        _fail("check_fit_seeded", "identical predictions from two fits with seed=3",
              f"max difference {np.abs(a - b).max():.3g}", "seed every random source (torch, numpy) from `seed`")


def check_save_load(ctx: CheckContext) -> None:
    """save() then load() gives a model with the same predictions."""
    _, _, batch = ctx.windows(ctx.probe)
    folder = ctx.tmpdir / f"saved-{ctx.cls.name}"
    ctx.model.save(folder)
    loaded = ctx.cls.load(folder)
    a, b = ctx.model.predict_proba(batch), loaded.predict_proba(batch)
    if not np.allclose(a, b, atol=1e-6):
        _fail("check_save_load", "the same predictions after save/load", f"max difference {np.abs(a - b).max():.3g}",
              "save every parameter and normalisation statistic")


def check_frame_path(ctx: CheckContext) -> None:
    """``predict_frames`` (if the model has one) equals ``predict_proba`` on every frame's causal window."""
    from dataclasses import replace

    present = ctx.probe.present.copy()
    present[0, present.shape[1] // 2:] = False  # a shorter episode too
    def cut(values: np.ndarray | None) -> np.ndarray | None:
        return None if values is None else values * present[..., None]

    ragged = replace(ctx.probe, present=present, lidar=cut(ctx.probe.lidar), skeleton=cut(ctx.probe.skeleton))
    for episodes in (ctx.probe, ragged):
        fast = ctx.model.predict_frames(episodes)
        if fast is None:
            return
        _, _, batch = ctx.windows(episodes)
        plain = np.asarray(ctx.model.predict_proba(batch))
        fast = np.asarray(fast)
        if fast.shape != plain.shape:
            _fail("check_frame_path", f"predict_frames of shape {plain.shape} (one row per present frame)",
                  f"shape {fast.shape}", "return the rows in np.nonzero(episodes.present) order")
        if not np.allclose(fast, plain, atol=1e-5):
            _fail("check_frame_path", "the same probabilities as predict_proba on each frame's causal window",
                  f"max difference {np.abs(fast - plain).max():.3g}",
                  "treat frames before the episode start as zeros with valid False, as the windows do")


CHECKS: tuple[Callable[[CheckContext], None], ...] = (
    check_interface, check_output_shape, check_snapshot_window, check_deterministic_predict,
    check_batch_independence, check_causality, check_front_padding, check_save_load, check_fit_seeded,
    check_frame_path,
)


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one check."""

    name: str
    passed: bool
    message: str
    seconds: float


def make_context(cls: type[Model], model: Model | None = None, tmpdir: Path | None = None,
                 train: Episodes | None = None, val: Episodes | None = None) -> CheckContext:
    """A context for ``cls``: ``model`` if given, else a quick fit of ``cls.for_checks()`` on synthetic data."""
    train = train if train is not None else synthetic_episodes(3, 120, seed=0)
    val = val if val is not None else synthetic_episodes(1, 120, seed=1)
    probe = synthetic_episodes(1, 40, seed=2)
    if model is None:
        model = cls.for_checks().fit(train, val, seed=0)
    folder = Path(tmpdir) if tmpdir is not None else Path(tempfile.mkdtemp(prefix="hint-check-"))
    return CheckContext(cls=cls, model=model, train=train, val=val, probe=probe, tmpdir=folder)


def run_checks(ctx: CheckContext, checks: tuple[Callable[[CheckContext], None], ...] = CHECKS,
               ) -> list[CheckResult]:
    """Run ``checks`` and collect their results (a failing check does not stop the others)."""
    results = []
    for check in checks:
        start = time.perf_counter()
        try:
            check(ctx)
            results.append(CheckResult(check.__name__, True, "ok", time.perf_counter() - start))
        except ModelCheckError as exc:
            results.append(CheckResult(check.__name__, False, str(exc), time.perf_counter() - start))
        except Exception as exc:  # a plugin's own bug: report it as a failed check, not a traceback
            results.append(CheckResult(check.__name__, False, f"{type(exc).__name__}: {exc}",
                                       time.perf_counter() - start))
    return results


@dataclass
class CheckSubject:
    """The model that ``hint-eval check-model`` checks."""

    cls: type[Model]
    model: Model | None  # None: make_context fits cls.for_checks() on synthetic data
    note: str | None = None  # why shipped weights that exist could not be used


def model_to_check(name: str, weights: str | Path | None = None, fresh: bool = False) -> CheckSubject:
    """Model ``name`` as ``check-model`` checks it: with ``weights`` if given, else (unless ``fresh``) its
    shipped weights, else a quick fit. Shipped weights that fail to load give a note, not an error."""
    from hint_eval.errors import ModelLoadError
    from hint_eval.models.registry import call_with_version, create, model_class

    cls = model_class(name)
    if weights is not None:
        return CheckSubject(cls, create(name, weights=weights))
    if fresh:
        return CheckSubject(cls, None)
    try:
        return CheckSubject(cls, call_with_version(cls.pretrained, None))
    except NotImplementedError:  # no shipped weights
        return CheckSubject(cls, None)
    except ModelLoadError as exc:
        return CheckSubject(cls, None, f"no usable shipped weights ({exc})")


def require_passed(cls: type[Model], results: list[CheckResult]) -> None:
    """Raise :class:`~hint_eval.errors.ModelCheckError` naming the failed checks of ``cls``, if any."""
    failed = [r.name for r in results if not r.passed]
    if failed:
        raise ModelCheckError(f"model {cls.name!r} failed {len(failed)} of {len(results)} checks: "
                              f"{', '.join(failed)}. See the messages above and docs/adding-a-model.md.")
