"""The public and private halves of the test episodes, drawn from the board secret.

Within each class, episodes are ordered by HMAC-SHA256(secret, episode id) and the first
half (rounded up) is public. So the halves are balanced per class, the same on every run of
the same board, and unknowable without the secret (which stays in the host's database).
"""

from __future__ import annotations

import hashlib
import hmac

import numpy as np

HALVES = ("public", "private")


def episode_digest(secret: str, episode_id: str) -> bytes:
    """HMAC-SHA256 of ``episode_id`` under the board ``secret``."""
    return hmac.new(secret.encode("utf-8"), str(episode_id).encode("utf-8"), hashlib.sha256).digest()


def public_mask(episode_ids: np.ndarray, labels: np.ndarray, secret: str) -> np.ndarray:
    """True for the episodes of the public half (``labels`` aligned with ``episode_ids``)."""
    ids = [str(e) for e in episode_ids]
    labels = np.asarray(labels)
    mask = np.zeros(len(ids), bool)
    for label in np.unique(labels):
        members = np.flatnonzero(labels == label)
        ordered = sorted(members, key=lambda i: episode_digest(secret, ids[i]))
        mask[ordered[: (len(ordered) + 1) // 2]] = True
    return mask
