"""Every causal window of whole episodes through :class:`baselines.stgcnn.STGCNNet`, sharing work between windows.

The window path runs 3 blocks over all ``W`` frames of each window, although consecutive windows
share ``W - 1`` frames. Inside a window, block ``k``'s output at position ``p`` depends on the frames
around ``p`` and on how close ``p`` is to the window's edges (each temporal convolution zero-pads at
the edges), never on where the window starts. The positions ``k * pad <= p <= W - 1 - k * pad`` all
see unclipped context (class "mid"); each of the ``k * pad`` positions at either edge has its own
clipped context. So every block is computed once per frame for each position class of its input
(1, 3 and 5 classes for the three blocks at ``W = 10``, kernel 3) and a window's pooled features are
the sum of its positions' class values at its frames. Same weights, the same operations in another
order: the probabilities equal the window path's up to float rounding (tests/hint_eval/test_frame_path.py).

Layout: joint-major ``(V, N, C)`` with ``N`` the frames of a few episodes, each front-padded with
``W - 1`` zero frames exactly as the window path pads. Every channel mix (graph conv, temporal taps,
residual) is then one GEMM on a ``(V * N, C)`` view, the joint aggregation one GEMM on ``(V, N * C)``,
and a temporal tap is a flat row shift: rows that cross a joint's or an episode's end are never read
by a window. Batch norms are folded into the convolutions (eval mode).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

MID = -1  # the class of the positions whose context no window edge clips
CHUNK_FRAMES = 1024  # padded frames per chunk: one 2.0 episode (609), whose block tensors stay in L2/L3


@dataclass(frozen=True)
class FoldedBlock:
    """One :class:`baselines.stgcnn.STBlock` in GEMM form, batch norms folded (eval mode)."""

    aggregate: torch.Tensor  # (K * V, V): row k * V + w, column v = adjacency_k[v, w] * importance
    mix: tuple[torch.Tensor, ...]  # K x (c_in, c_out): the graph conv's 1x1 weights, BN1 folded
    mix_bias: torch.Tensor  # (c_out,)
    taps: tuple[torch.Tensor, ...]  # kernel x (c_out, c_out): the temporal conv, BN2 folded
    residual: torch.Tensor | None  # (c_in, c_out) conv with its BN folded; None: identity
    bias: torch.Tensor  # (c_out,): temporal conv bias and BN2 shift, plus the residual's bias
    pad: int


def _bn(bn: torch.nn.BatchNorm2d) -> tuple[torch.Tensor, torch.Tensor]:
    scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
    return scale, bn.bias - bn.running_mean * scale


def fold(block) -> FoldedBlock:
    """``block`` (an :class:`~baselines.stgcnn.STBlock`) as GEMM operands."""
    gcn = block.gcn
    k = gcn.k
    adjacency = gcn.A * gcn.importance  # (K, V, V) [k, v, w]
    v = adjacency.shape[1]
    weight = gcn.conv.weight[:, :, 0, 0]  # (c_out, K * c_in), channel k * c_in + c
    c_in = weight.shape[1] // k
    s1, t1 = _bn(block.tcn[0])
    mix = tuple((weight[:, i * c_in:(i + 1) * c_in] * s1[:, None]).t().contiguous() for i in range(k))
    conv, (s2, t2) = block.tcn[2], _bn(block.tcn[3])
    taps = conv.weight[:, :, :, 0] * s2[:, None, None]  # (c_out, c_out, kernel)
    bias = conv.bias * s2 + t2
    residual = None
    if not isinstance(block.residual, torch.nn.Identity):
        sr, tr = _bn(block.residual[1])
        residual = (block.residual[0].weight[:, :, 0, 0] * sr[:, None]).t().contiguous()
        bias = bias + block.residual[0].bias * sr + tr
    return FoldedBlock(
        aggregate=adjacency.transpose(1, 2).reshape(k * v, v).contiguous(), mix=mix,
        mix_bias=gcn.conv.bias * s1 + t1, taps=tuple(taps[:, :, i].t().contiguous() for i in range(taps.shape[2])),
        residual=residual, bias=bias, pad=conv.padding[0],
    )


def position_class(depth: int, pad: int, window: int) -> Callable[[int], int]:
    """Window position -> its class after ``depth`` blocks: itself near an edge, else :data:`MID`."""
    reach = depth * pad
    return lambda p: p if p < reach or p > window - 1 - reach else MID


def run_block(block: FoldedBlock, inputs: dict[int, torch.Tensor], before: Callable[[int], int],
              after: Callable[[int], int], window: int, frames: int, joints: int) -> dict[int, torch.Tensor]:
    """Block outputs ``(V * N, c_out)`` per class of ``after`` from the inputs per class of ``before``."""
    relu = {}
    for cls, x in inputs.items():
        c_in = x.shape[1]
        parts = torch.mm(block.aggregate, x.view(joints, frames * c_in)).view(len(block.mix), joints * frames, c_in)
        g = torch.addmm(block.mix_bias, parts[0], block.mix[0])
        for part, mix in zip(parts[1:], block.mix[1:], strict=True):
            g.addmm_(part, mix)
        relu[cls] = g.relu_()
    outputs: dict[int, torch.Tensor] = {}
    for p in range(window):
        cls = after(p)
        if cls in outputs:
            continue
        x = inputs[before(p)]
        acc = x + block.bias if block.residual is None else torch.addmm(block.bias, x, block.residual)
        for i, tap in enumerate(block.taps):
            j = i - block.pad  # this tap reads position p + j, zero-padded outside the window
            if not 0 <= p + j < window:
                continue
            src = relu[before(p + j)]
            if j == 0:
                acc.addmm_(src, tap)
            elif j > 0:
                acc[:-j].addmm_(src[j:], tap)
            else:
                acc[-j:].addmm_(src[:j], tap)
        outputs[cls] = acc.relu_()
    return outputs


def episode_proba(net, skeleton: torch.Tensor, valid: torch.Tensor, window: int,
                  chunk_frames: int = CHUNK_FRAMES) -> torch.Tensor:
    """Probabilities (N, 3) of the windows ending at every frame where ``valid`` (E, F) is set, row-major order.

    ``skeleton`` is (E, F, 135) float32 with zeros where a frame is absent; ``net`` is in eval mode.
    """
    blocks = [fold(b) for b in net.blocks]
    x = net.inp(skeleton, valid)  # (E, F, V, 4), zero where not valid
    e, f, v, _ = x.shape
    x = torch.cat([x, valid[:, :, None, None].expand(-1, -1, v, 1)], dim=-1)
    length = f + window - 1
    x = torch.cat([x.new_zeros(e, window - 1, v, x.shape[-1]), x], dim=1)  # front padding: zero frames
    rows, cols = np.nonzero(valid.numpy())
    per = max(1, chunk_frames // length)
    pad = blocks[0].pad if blocks else 0
    out = []
    for first in range(0, e, per):
        last = min(e, first + per)
        n = (last - first) * length
        inputs = {MID: x[first:last].reshape(n, v, -1).transpose(0, 1).reshape(v * n, -1)}  # joint-major
        classes = position_class(0, pad, window)
        for depth, block in enumerate(blocks, start=1):
            after = position_class(depth, pad, window)
            inputs = run_block(block, inputs, classes, after, window, n, v)
            classes = after
        ones = x.new_ones(1, v)
        pooled = {cls: torch.mm(ones, t.view(v, -1)).view(n, -1) for cls, t in inputs.items()}  # summed over joints
        keep = (rows >= first) & (rows < last)
        starts = torch.from_numpy((rows[keep] - first) * length + cols[keep])  # a window's first padded frame
        total = pooled[classes(0)][starts]
        for p in range(1, window):
            total = total + pooled[classes(p)][starts + p]
        out.append(torch.softmax(net.head(total / (window * v)), dim=-1))
    return torch.cat(out) if out else torch.zeros(0, 3)
