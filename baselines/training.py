"""The training loop the learned baselines share: seeded, AdamW, early stopping on the val split.

Each epoch draws ``samples_per_epoch`` random windows (every frame of every training episode
is a candidate end frame, front padding included), ``approach_share`` of them from the
*approach phase* (an episode's frames up to its last trigger, where intention is decided; the
rest of an episode, mostly standing near the robot once it has shown, is most of its frames).
After each epoch the model is scored on the validation split's trigger snapshots, cut with the
release gate's own rule (:mod:`hint_data.triggers`), and the
best state by ``select_on`` (accuracy over all trigger snapshots, then their loss) is kept.
Training stops after ``patience`` epochs without improvement, ``max_epochs`` or ``max_seconds``
of the process's CPU time (checked before every batch, so an epoch can end early; that partial
epoch is still validated). CPU seconds, not wall seconds, so a loaded machine trains the same.
"""

from __future__ import annotations

import copy
import time
import warnings
from typing import Any

import numpy as np
import torch

from hint_data import triggers as gate_triggers
from hint_data.torch_data import WindowDataset
from hint_data.windows import Episodes
from schemas.kit.params import Interval, OneOf, Param

TRAIN_DEFAULTS: dict[str, Any] = {
    "lr": 2e-3, "weight_decay": 1e-4, "batch_size": 256, "max_epochs": 40, "patience": 8,
    "samples_per_epoch": 30000, "max_seconds": 150.0, "val_stride": 5, "future": 0,
    "noise_augment": 0.1, "velocity_noise_factor": 3.0, "approach_share": 0.8, "select_on": "triggers",
}
SELECT_ON: tuple[str, ...] = ("triggers", "reference", "frames")
# hyper-parameters checked when training starts (the model's config; the caller is the model's fit)
SELECT_ON_PARAM = Param("select_on", OneOf(SELECT_ON),
                        fix="It names the validation score that keeps the best epoch (default 'triggers').")
APPROACH_SHARE = Param("approach_share", Interval(float, 0, 1),
                       fix="It is the share of training windows drawn from approaches (default 0.8).")


def augment(batch: dict[str, torch.Tensor], max_sigma: float, velocity_factor: float,
            generator: torch.Generator) -> dict[str, torch.Tensor]:
    """Sensor-noise augmentation after docs/design.md section 4: per window a sigma ~ U(0, ``max_sigma``) m.

    Gaussian noise of that std goes on the human and robot positions, ``velocity_factor`` times
    it on the human velocities (the tracker differentiates noisy detections) and the same std
    on the x, y, z of every visible skeleton landmark. Padding and unseen landmarks stay zero;
    labels and future-pose targets stay clean.
    """
    if max_sigma <= 0:
        return batch
    out = dict(batch)
    n = batch["label"].shape[0]
    sigma = torch.rand(n, generator=generator) * max_sigma
    valid = batch["valid"].float()
    if "lidar" in batch:
        lidar = batch["lidar"].float()
        noise = torch.randn(lidar.shape, generator=generator) * sigma[:, None, None]
        scale = torch.zeros(9)
        scale[[0, 1, 3, 4]] = 1.0
        scale[[6, 7]] = velocity_factor
        out["lidar"] = lidar + noise * scale * valid[..., None]
    if "skeleton" in batch:
        skel = batch["skeleton"].float()
        joints = skel[..., :132].reshape(*skel.shape[:2], 33, 4)
        seen = (joints[..., 3:4] > 0).float()
        noise = torch.randn(joints[..., :3].shape, generator=generator) * sigma[:, None, None, None]
        noisy = torch.cat([joints[..., :3] + noise * seen, joints[..., 3:]], dim=-1)
        out["skeleton"] = torch.cat([noisy.reshape(*skel.shape[:2], 132), skel[..., 132:]], dim=-1)
    return out


def _settings(model: Any) -> dict[str, Any]:
    settings = {k: model.cfg.get(k, v) for k, v in TRAIN_DEFAULTS.items()}
    caller = f"{type(model).__name__}.fit"
    SELECT_ON_PARAM.check(settings["select_on"], ValueError, caller=caller)
    settings["approach_share"] = APPROACH_SHARE.check(settings["approach_share"], ValueError, caller=caller)
    return settings


def approach_frames(episodes: Episodes) -> np.ndarray:
    """(E, T) mask of each episode's approach phase (:func:`hint_data.triggers.approach_frames`)."""
    return gate_triggers.approach_frames(episodes)


def trigger_windows(episodes: Episodes) -> dict[str, Any]:
    """:func:`hint_data.triggers.trigger_windows` with the arrays as torch tensors (a training batch)."""
    w = gate_triggers.trigger_windows(episodes)
    return {**w, **{k: torch.from_numpy(w[k]) for k in ("lidar", "skeleton", "valid", "label")}}


trigger_scores = gate_triggers.trigger_scores


@torch.no_grad()
def evaluate_triggers(model: Any, windows: dict[str, Any]) -> dict[str, float]:
    """:func:`trigger_scores` of ``model.net`` on ``windows`` (from :func:`trigger_windows`)."""
    model.net.eval()
    cut = {k: windows[k][:, -model.window:] for k in ("lidar", "skeleton", "valid")}
    proba = model.net(*model.torch_inputs(cut)).numpy()
    return trigger_scores(proba, windows)


def epoch_order(n_all: int, approach: torch.Tensor, n: int, share: float, generator: torch.Generator) -> torch.Tensor:
    """``n`` window indices: ``share`` of them drawn from ``approach`` (indices), the rest from all ``n_all``."""
    n_approach = round(min(n, n_all) * share) if len(approach) else 0
    picks = [approach[torch.randint(len(approach), (n_approach,), generator=generator)]] if n_approach else []
    picks.append(torch.randperm(n_all, generator=generator)[: min(n, n_all) - n_approach])
    if len(picks) == 1:
        return picks[0]  # uniform: the draw of the loop before approach sampling
    order = torch.cat(picks)
    return order[torch.randperm(len(order), generator=generator)]


def present_frames(episodes: Episodes, key: str, limit: int = 60000, seed: int = 0) -> torch.Tensor:
    """Up to ``limit`` real frames of ``key`` as an (N, 1, F) tensor, for fitting input statistics."""
    data = getattr(episodes, key)
    values = data[episodes.present]
    if len(values) > limit:
        values = values[np.random.default_rng(seed).choice(len(values), limit, replace=False)]
    return torch.from_numpy(np.ascontiguousarray(values))[:, None, :]


@torch.no_grad()
def evaluate(model: Any, dataset: WindowDataset, batch_size: int = 2048) -> tuple[float, float]:
    """(accuracy, mean loss) of ``model`` on every window of ``dataset``."""
    model.net.eval()
    correct, loss_sum, n = 0, 0.0, 0
    for batch in dataset.batches(batch_size, shuffle=False):
        proba = model.net(*model.torch_inputs(batch))
        label = batch["label"]
        correct += int((proba.argmax(dim=1) == label).sum())
        loss_sum += float(model.loss(model.net, batch)) * len(label)
        n += len(label)
    return correct / max(n, 1), loss_sum / max(n, 1)


def train_model(model: Any, train: Episodes, val: Episodes | None, seed: int = 0, progress: bool = False) -> None:
    """Fit ``model.net`` in place; record the run in ``model.training_info``."""
    settings = _settings(model)
    torch.manual_seed(seed)
    np.random.seed(seed)
    generator = torch.Generator().manual_seed(seed)
    model.net = model.build_net()
    model.fit_stats(train)
    train_ds = WindowDataset(train, model.window, 1, model.modality, future=settings["future"])
    approach = torch.empty(0, dtype=torch.int64)
    if settings["approach_share"] > 0:
        phase = torch.from_numpy(approach_frames(train))
        approach = torch.nonzero(phase[train_ds.e, train_ds.f])[:, 0]
    has_val = val is not None and val.n_episodes > 0
    select_on = settings["select_on"] if has_val else "train"
    val_ds = triggers = None
    fallback = None
    if select_on != "frames" and has_val:
        triggers = trigger_windows(val)
        if not len(triggers["label"]):  # episodes too short for any trigger: fall back to every val window
            select_on, triggers = "frames", None
            fallback = "the val split has no trigger snapshot: selected on every val window"
        elif select_on == "reference" and not triggers["reference"].any():
            # every epoch would score NaN, so epoch 1 would be kept and training would stop after `patience`
            select_on = "triggers"
            fallback = "the val split has no reference-condition snapshot: selected on all trigger snapshots"
    if fallback is not None:
        warnings.warn(f"train {model.name}: {fallback} (select_on={settings['select_on']!r})", stacklevel=2)
    if select_on == "frames":
        val_ds = WindowDataset(val, model.window, settings["val_stride"], model.modality, future=settings["future"])
    optimiser = torch.optim.AdamW(model.net.parameters(), lr=settings["lr"], weight_decay=settings["weight_decay"])
    best_key, best_state, bad, history = None, None, 0, []
    # The budget counts the process's CPU seconds, not wall time: on a shared or loaded machine a
    # wall-clock budget trains fewer batches (a model at a quarter of a core ran 2 of its 10 epochs),
    # so the same settings would give a worse model depending on what else was running.
    start, cpu_start = time.perf_counter(), time.process_time()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=settings["max_epochs"], desc=f"train {model.name}", unit="epoch", leave=True, disable=None)
    stopped = "max_epochs"
    for epoch in range(settings["max_epochs"]):
        model.net.train()
        order = epoch_order(len(train_ds), approach, settings["samples_per_epoch"], settings["approach_share"],
                            generator)
        total, count = 0.0, 0
        out_of_time = False
        for lo in range(0, len(order), settings["batch_size"]):
            if time.process_time() - cpu_start > settings["max_seconds"]:
                out_of_time = True  # stop mid-epoch; the partial epoch is still validated
                break
            batch = augment(train_ds.gather(order[lo : lo + settings["batch_size"]]), settings["noise_augment"],
                            settings["velocity_noise_factor"], generator)
            loss = model.loss(model.net, batch)
            optimiser.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.net.parameters(), 5.0)
            optimiser.step()
            total += loss.item() * len(batch["label"])
            count += len(batch["label"])
        if count == 0:
            stopped = "max_seconds"
            break
        row: dict[str, Any] = {"epoch": epoch + 1, "train_loss": round(total / count, 5), "windows": count}
        if val_ds is not None:
            val_acc, val_loss = evaluate(model, val_ds)
            row.update(val_accuracy=round(val_acc, 5), val_loss=round(val_loss, 5))
        if triggers is not None:
            row.update(evaluate_triggers(model, triggers))
        history.append(row)
        key = _selection_key(row, select_on)
        if best_key is None or key > best_key:
            best_key, best_state, bad = key, copy.deepcopy(model.net.state_dict()), 0
        else:
            bad += 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix(_progress_figures(key, select_on))
        if bad >= settings["patience"]:
            stopped = "early_stopping"
            break
        if out_of_time or time.process_time() - cpu_start > settings["max_seconds"]:
            stopped = "max_seconds"
            break
    if bar is not None:
        bar.close()
    model.net.load_state_dict(best_state)
    model.net.eval()
    best = max(history, key=lambda h: _selection_key(h, select_on))
    info: dict[str, Any] = {
        "seed": seed, "settings": settings, "selected_on": select_on, "epochs_run": len(history),
        "stopped_by": stopped, "best_epoch": best["epoch"],
        "val_windows": len(val_ds) if val_ds is not None else 0, "train_windows": len(train_ds),
        "approach_windows": len(approach),
        "seconds": round(time.perf_counter() - start, 1), "cpu_seconds": round(time.process_time() - cpu_start, 1),
        "history": history,
        "n_parameters": model.n_parameters(), "torch_threads": torch.get_num_threads(),
    }
    info.update({k: v for k, v in best.items() if k.startswith(("val_", "trigger_", "reference_"))})
    if triggers is not None:
        info["val_snapshots"] = len(triggers["label"])
    if fallback is not None:
        info["selection_fallback"] = fallback
    model.training_info = info


def _progress_figures(key: tuple[float, float], select_on: str) -> dict[str, str]:
    """The progress bar's names for :func:`_selection_key`'s two figures (not always an accuracy and a loss)."""
    if select_on == "reference":
        return {"reference_acc": f"{key[0]:.3f}", "trigger_acc": f"{key[1]:.3f}"}
    if select_on == "train":
        return {"train_loss": f"{-key[1]:.3f}"}
    prefix = "val" if select_on == "frames" else "trigger"
    return {f"{prefix}_acc": f"{key[0]:.3f}", f"{prefix}_loss": f"{-key[1]:.3f}"}


def _selection_key(row: dict[str, Any], select_on: str) -> tuple[float, float]:
    """Higher is better: (accuracy, -loss) on what ``select_on`` names; without a val split, -train loss."""
    if select_on == "frames":
        return row["val_accuracy"], -row["val_loss"]
    if select_on == "triggers":
        return row["trigger_accuracy"], -row["trigger_loss"]
    if select_on == "reference":
        return row["reference_accuracy"], row["trigger_accuracy"]
    return 0.0, -row["train_loss"]
