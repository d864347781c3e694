"""A sliding-window torch dataset over training episodes (front padding + validity mask).

Windows are gathered with tensor indexing from one front-padded tensor per modality, so a
batch of thousands of windows costs one indexing operation, not thousands of ``__getitem__``
calls: use :meth:`WindowDataset.batches` for training loops (a ``DataLoader`` also works).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import torch

from hint_data.params import MODALITY, check
from hint_data.windows import Episodes

MODALITY_KEYS = {"lidar": ("lidar",), "skeleton": ("skeleton",), "both": ("lidar", "skeleton")}


class WindowDataset(torch.utils.data.Dataset):
    """Windows of ``window`` frames ending at every ``stride``-th frame of every episode.

    Each item is a dict: the modality's arrays (``lidar`` (W, 9), ``skeleton`` (W, 135)),
    ``valid`` (W,) bool (False on front padding), ``label`` (int64) and, when ``future > 0``,
    ``future`` (future, 135) skeleton frames after the window with ``future_valid`` (future,).

    Args:
        episodes: labelled episodes (one split).
        window: frames per window, the predicted frame last.
        stride: keep every ``stride``-th end frame (1 = every frame).
        modality: "lidar", "skeleton" or "both".
        future: skeleton frames after the window to return as targets (0 = none).
        min_frame: first end frame used (0 = from the episode start, with front padding).
    """

    def __init__(self, episodes: Episodes, window: int, stride: int = 1, modality: str = "lidar",
                 future: int = 0, min_frame: int = 0) -> None:
        if episodes.label is None:
            raise ValueError("WindowDataset needs labelled episodes")
        check(MODALITY, modality, "WindowDataset")
        self.window, self.future, self.keys = window, future, MODALITY_KEYS[modality]
        self.arrays: dict[str, torch.Tensor] = {}
        for key in self.keys:
            data = getattr(episodes, key)
            if data is None:
                raise ValueError(f"episodes were loaded without {key}")
            self.arrays[key] = torch.from_numpy(self._pad(data, window - 1, 0))
        self.present = torch.from_numpy(self._pad(episodes.present, window - 1, future))
        if future:
            if episodes.skeleton is None:
                raise ValueError("future targets need skeleton episodes")
            self.future_src = torch.from_numpy(self._pad(episodes.skeleton, window - 1, future))
        self.label = torch.from_numpy(episodes.label.astype(np.int64))
        e, f = np.nonzero(episodes.present)
        keep = (f % stride == 0) & (f >= min_frame)
        self.e = torch.from_numpy(e[keep].astype(np.int64))
        self.f = torch.from_numpy(f[keep].astype(np.int64))

    @staticmethod
    def _pad(a: np.ndarray, front: int, back: int) -> np.ndarray:
        widths = [(0, 0), (front, back)] + [(0, 0)] * (a.ndim - 2)
        return np.ascontiguousarray(np.pad(a, widths))

    def __len__(self) -> int:
        return int(self.e.shape[0])

    def gather(self, index: torch.Tensor) -> dict[str, torch.Tensor]:
        """The items ``index`` (a 1-D int64 tensor) stacked into one batch dict."""
        e, f = self.e[index], self.f[index]
        steps = f[:, None] + torch.arange(self.window)  # padded coordinates of frames f-W+1 .. f
        out = {key: arr[e[:, None], steps] for key, arr in self.arrays.items()}
        out["valid"] = self.present[e[:, None], steps]
        out["label"] = self.label[e]
        if self.future:
            ahead = f[:, None] + self.window + torch.arange(self.future)
            out["future"] = self.future_src[e[:, None], ahead]
            out["future_valid"] = self.present[e[:, None], ahead]
        return out

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        item = self.gather(torch.tensor([i]))
        return {k: v[0] for k, v in item.items()}

    def batches(self, batch_size: int, shuffle: bool = True, generator: torch.Generator | None = None,
                ) -> Iterator[dict[str, torch.Tensor]]:
        """Iterate over the dataset in batches (a seeded ``generator`` makes the order reproducible)."""
        order = torch.randperm(len(self), generator=generator) if shuffle else torch.arange(len(self))
        for start in range(0, len(order), batch_size):
            yield self.gather(order[start : start + batch_size])
