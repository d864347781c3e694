"""The training loop the learned baselines share: seeded, AdamW, early stopping on the val split.

Each epoch draws ``samples_per_epoch`` random windows (every frame of every training episode
is a candidate end frame, front padding included); after each epoch the model is scored on a
fixed set of validation windows and the best state (by validation accuracy, then loss) is kept.
Training stops after ``patience`` epochs without improvement, ``max_epochs`` or ``max_seconds``
of the process's CPU time (checked before every batch, so an epoch can end early; that partial
epoch is still validated). CPU seconds, not wall seconds, so a loaded machine trains the same.
"""

from __future__ import annotations

import copy
import time
from typing import Any

import numpy as np
import torch

from hint_data.torch_data import WindowDataset
from hint_data.windows import Episodes

TRAIN_DEFAULTS: dict[str, Any] = {
    "lr": 2e-3, "weight_decay": 1e-4, "batch_size": 256, "max_epochs": 40, "patience": 8,
    "samples_per_epoch": 30000, "max_seconds": 150.0, "val_stride": 5, "future": 0,
    "noise_augment": 0.1, "velocity_noise_factor": 3.0,
}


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
    return {k: model.cfg.get(k, v) for k, v in TRAIN_DEFAULTS.items()}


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
    val_ds = None
    if val is not None and val.n_episodes:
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
        order = torch.randperm(len(train_ds), generator=generator)[: settings["samples_per_epoch"]]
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
        val_acc, val_loss = evaluate(model, val_ds) if val_ds is not None else (float("nan"), total / count)
        if count == 0:
            stopped = "max_seconds"
            break
        history.append({"epoch": epoch + 1, "train_loss": round(total / max(count, 1), 5), "windows": count,
                        "val_accuracy": round(val_acc, 5), "val_loss": round(val_loss, 5)})
        key = (val_acc if val_ds is not None else 0.0, -val_loss)
        if best_key is None or key > best_key:
            best_key, best_state, bad = key, copy.deepcopy(model.net.state_dict()), 0
        else:
            bad += 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix(val_acc=f"{val_acc:.3f}", val_loss=f"{val_loss:.3f}")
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
    best = max(history, key=lambda h: (h["val_accuracy"] if val_ds is not None else 0.0, -h["val_loss"]))
    model.training_info = {
        "seed": seed, "settings": settings, "epochs_run": len(history), "stopped_by": stopped,
        "best_epoch": best["epoch"], "val_accuracy": best["val_accuracy"], "val_loss": best["val_loss"],
        "val_windows": len(val_ds) if val_ds is not None else 0, "train_windows": len(train_ds),
        "seconds": round(time.perf_counter() - start, 1), "cpu_seconds": round(time.process_time() - cpu_start, 1),
        "history": history,
        "n_parameters": model.n_parameters(), "torch_threads": torch.get_num_threads(),
    }
