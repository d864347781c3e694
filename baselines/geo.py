"""``geo``: the paper's zero-training geometric heuristic, thresholds chosen on the validation split.

Over the last ``window`` frames (1 s) of the LiDAR state:

* alignment ``c_R = (1 + u_R . v) / 2``, with ``u_R`` the unit vector from the human to the
  robot at the current frame and ``v`` the unit direction of the mean recent velocity;
* direction consistency ``R`` = length of the mean of the per-frame unit velocity vectors
  (frames slower than ``min_speed`` count as zero vectors), 1 for a straight walk, ~0 when the
  direction fluctuates or the person stands.

Rule: ``R < r_min`` -> neutral; else ``c_R >= c_high`` -> collaborative; ``c_R <= c_low`` ->
adversarial; otherwise neutral. The three thresholds are the grid point with the best accuracy
on the validation split's trigger frames (``fit``; the protocol's spatial and temporal
triggers located on the val episodes' own tracked state, :func:`trigger_frames`). The rule
gives a hard class; its probability is ``confidence`` and the other two share the rest (so
the argmax is exactly the rule).
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from baselines.shipped import CODE_URL, shipped_weights
from hint_eval.api import Batch, Model, ModelLoadError, last_frames

GRID_R = np.round(np.linspace(0.2, 0.95, 16), 3)
GRID_HIGH = np.round(np.linspace(0.5, 0.995, 34), 3)
GRID_LOW = np.round(np.linspace(0.025, 0.95, 38), 3)


def trigger_frames(episodes: Any) -> np.ndarray:
    """(E, T) mask of the frames the test protocol probes, found on ``episodes``' own tracked state.

    Temporal: frames 10, 30, 50, 70, 90 (1-9 s). Spatial: the first frame at which the tracked
    distance to the robot is <= each of the release's spatial trigger distances (``episodes.spatial_triggers``:
    1-5 m, on 3.0 2-5 m). On the validation split, never the test set.
    """
    import schemas

    layout = schemas.layout()
    rate = int(layout["rate_hz"])
    mask = np.zeros(episodes.present.shape, bool)
    for tau in layout["triggers"]["temporal"]:
        if tau * rate < mask.shape[1]:
            mask[:, tau * rate] = True
    lidar = episodes.lidar
    d = np.hypot(lidar[..., 3] - lidar[..., 0], lidar[..., 4] - lidar[..., 1])
    ok = episodes.present & (d > 0)
    if episodes.track_valid is not None:
        ok &= episodes.track_valid
    spatial = episodes.spatial_triggers
    for radius in layout["triggers"]["spatial"] if spatial is None else spatial:
        hit = ok & (d <= radius)
        first = hit.argmax(axis=1)
        rows = np.flatnonzero(hit.any(axis=1))
        mask[rows, first[rows]] = True
    return mask & episodes.present


class GeoModel(Model):
    """Velocity-direction alignment + consistency heuristic (no learned parameters)."""

    name: ClassVar[str] = "geo"
    modality: ClassVar[str] = "lidar"
    window: ClassVar[int] = 10
    trainable: ClassVar[bool] = False
    code_url: ClassVar[str] = CODE_URL

    def __init__(self, r_min: float = 0.6, c_high: float = 0.8, c_low: float = 0.3, min_speed: float = 0.1,
                 confidence: float = 0.8) -> None:
        self.r_min, self.c_high, self.c_low = float(r_min), float(c_high), float(c_low)
        self.min_speed, self.confidence = float(min_speed), float(confidence)
        self.training_info: dict[str, Any] = {}

    # ---- the heuristic ----------------------------------------------------------------------
    def scores(self, batch: Batch) -> tuple[np.ndarray, np.ndarray]:
        """(c_R, R) for every window of ``batch``, vectorised."""
        cut = last_frames(batch, self.window, ("lidar", "valid"))
        lidar, valid = cut["lidar"].astype(np.float64), cut["valid"].astype(bool)
        vel = lidar[..., 6:8] * valid[..., None]
        speed = np.linalg.norm(vel, axis=-1)
        moving = speed >= self.min_speed
        unit = np.where(moving[..., None], vel / np.maximum(speed, 1e-9)[..., None], 0.0)
        n = np.maximum(valid.sum(axis=1), 1)
        consistency = np.linalg.norm(unit.sum(axis=1), axis=-1) / n
        mean_v = vel.sum(axis=1)
        v_hat = mean_v / np.maximum(np.linalg.norm(mean_v, axis=-1, keepdims=True), 1e-9)
        last = lidar[:, -1]
        to_robot = last[:, 0:2] - last[:, 3:5]
        u = to_robot / np.maximum(np.linalg.norm(to_robot, axis=-1, keepdims=True), 1e-9)
        return (1.0 + (u * v_hat).sum(axis=-1)) / 2.0, consistency

    @staticmethod
    def rule(c: np.ndarray, r: np.ndarray, r_min: float, c_high: float, c_low: float) -> np.ndarray:
        """The class (0 adversarial, 1 collaborative, 2 neutral) of each (c_R, R)."""
        out = np.full(c.shape, 2, np.int64)
        moving = r >= r_min
        out[moving & (c <= c_low)] = 0
        out[moving & (c >= c_high)] = 1
        return out

    def _proba(self, classes: np.ndarray) -> np.ndarray:
        p = np.full((len(classes), 3), (1.0 - self.confidence) / 2.0)
        p[np.arange(len(classes)), classes] = self.confidence
        return p

    def predict_proba(self, batch: Batch) -> np.ndarray:
        """Probabilities (B, 3); batch size 1 takes a pure-Python path (numpy's per-call cost dominates)."""
        if len(batch["valid"]) == 1:
            return self._proba(np.array([self._one(batch)]))
        c, r = self.scores(batch)
        return self._proba(self.rule(c, r, self.r_min, self.c_high, self.c_low))

    def _one(self, batch: Batch) -> int:
        lidar, valid = batch["lidar"][0], batch["valid"][0]
        w = min(self.window, len(valid))
        rows, flags = lidar[-w:].tolist(), valid[-w:].tolist()
        sx = sy = ux = uy = 0.0
        n = 0
        for row, ok in zip(rows, flags, strict=True):
            if not ok:
                continue
            n += 1
            vx, vy = row[6], row[7]
            sx += vx
            sy += vy
            s = (vx * vx + vy * vy) ** 0.5
            if s >= self.min_speed:
                ux += vx / s
                uy += vy / s
        last = rows[-1]
        consistency = (ux * ux + uy * uy) ** 0.5 / max(n, 1)
        if consistency < self.r_min:
            return 2
        dx, dy = last[0] - last[3], last[1] - last[4]
        dn = max((dx * dx + dy * dy) ** 0.5, 1e-9)
        vn = max((sx * sx + sy * sy) ** 0.5, 1e-9)
        c = (1.0 + (dx * sx + dy * sy) / (dn * vn)) / 2.0
        return 0 if c <= self.c_low else (1 if c >= self.c_high else 2)

    # ---- Model interface --------------------------------------------------------------------
    def fit(self, train: Any, val: Any = None, seed: int = 0, progress: bool = False) -> GeoModel:
        """Choose (r_min, c_high, c_low) with the best accuracy on every frame of ``val`` (else ``train``)."""
        from hint_data.windows import causal_windows

        data = val if val is not None and val.n_episodes else train
        keep = trigger_frames(data)
        cs, rs, ys = [], [], []
        for e, f, batch in causal_windows(data, self.window, ("lidar",), batch_size=65536):
            sel = keep[e, f]
            c, r = self.scores({k: v[sel] for k, v in batch.items()})
            cs.append(c)
            rs.append(r)
            ys.append(data.label[e[sel]])
        c, r, y = np.concatenate(cs), np.concatenate(rs), np.concatenate(ys)
        best = (-1.0, None)
        for r_min, c_high, c_low in itertools.product(GRID_R, GRID_HIGH, GRID_LOW):
            if c_low >= c_high:
                continue
            acc = float((self.rule(c, r, r_min, c_high, c_low) == y).mean())
            if acc > best[0]:
                best = (acc, (float(r_min), float(c_high), float(c_low)))
        self.r_min, self.c_high, self.c_low = best[1]
        self.training_info = {"selected_on": ("val" if data is val else "train") + " trigger frames",
                              "val_accuracy": round(best[0], 5),
                              "frames": len(y), "seed": seed, "grid": {"r_min": GRID_R.tolist(),
                              "c_high": GRID_HIGH.tolist(), "c_low": GRID_LOW.tolist()}}
        return self

    def config(self) -> dict[str, Any]:
        return {"r_min": self.r_min, "c_high": self.c_high, "c_low": self.c_low, "min_speed": self.min_speed,
                "confidence": self.confidence, "window": self.window}

    def save(self, path: str | Path) -> None:
        """Write ``geo.json`` (thresholds) and ``training.json`` into the folder ``path``."""
        from schemas.kit.atomic import write_bytes_atomically

        folder = Path(path)
        params = {k: v for k, v in self.config().items() if k != "window"}
        write_bytes_atomically(folder / "geo.json", json.dumps({"format_version": 1, "name": self.name, **params},
                                                          indent=2) + "\n")
        training = json.dumps(self.training_info, indent=2, sort_keys=True) + "\n"
        write_bytes_atomically(folder / "training.json", training)

    @classmethod
    def load(cls, path: str | Path) -> GeoModel:
        file = Path(path) / "geo.json"
        if not file.is_file():
            raise ModelLoadError(f"{file} is missing: expected the thresholds of model 'geo' written by save(). "
                                 f"Choose them with 'hint-eval train --models geo'.")
        try:
            params = json.loads(file.read_text(encoding="utf-8"))
            model = cls(**{k: params[k] for k in ("r_min", "c_high", "c_low", "min_speed", "confidence")})
        except (ValueError, KeyError, TypeError) as exc:
            raise ModelLoadError(f"{file} is not a valid geo thresholds file ({exc}); "
                                 f"rerun 'hint-eval train --models geo'.") from None
        info = Path(path) / "training.json"
        model.training_info = json.loads(info.read_text(encoding="utf-8")) if info.is_file() else {}
        return model

    @classmethod
    def default_weights_path(cls, version: str | None = None) -> Path:
        """The shipped thresholds folder of dataset ``version`` (default: the default version)."""
        return shipped_weights(cls.name, version)

    @classmethod
    def pretrained(cls, version: str | None = None) -> GeoModel:
        """The thresholds shipped under ``baselines/weights/<version>/geo/`` for dataset ``version``."""
        return cls.load(shipped_weights(cls.name, version))
