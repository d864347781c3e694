"""Release version presets (``schemas/versions.json``) and the seeds and ids derived from them.

``schemas/versions.json`` is data shared with ``hint_data`` (which adds the hosting fields); the
generator reads only ``episodes_per_class``, ``seed`` and ``config``.

Per-episode seeds are arithmetic, so they are disjoint by construction and easy to reproduce::

    seed(split, label, k) = base * 1_000_000 + SPLIT_OFFSET[split] + label * 100_000 + k

with ``SPLIT_OFFSET = {"train": 0, "test": 500_000}`` and ``k < 100_000`` the episode's index
within its class. Test episode ids are the first 12 hex digits of
``sha256("hint-<version>:test:<base>:<label>:<k>")``: opaque, and sorted they do not group by class.
"""

from __future__ import annotations

import difflib
import hashlib
from dataclasses import dataclass
from typing import Any

import schemas
from generator.errors import ReleaseError

SPLIT_OFFSET = {"train": 0, "test": 500_000}
MAX_EPISODES_PER_CLASS = 10_000
SEED_RULE = "episode seed = base * 1000000 + split_offset[split] + label * 100000 + k (k: index within the class)"


@dataclass(frozen=True)
class Preset:
    """What to generate for one release version."""

    version: str
    train_per_class: int
    test_per_class: int
    seed: int
    config: str
    description: str


def known_versions() -> list[str]:
    """Every version in ``schemas/versions.json``."""
    return sorted(k for k in schemas.load("versions.json") if not k.startswith("$"))


def preset(version: str, episodes_per_class: int | None = None, seed: int | None = None) -> Preset:
    """The preset of ``version``, with the optional overrides; unknown versions raise :class:`ReleaseError`."""
    table: dict[str, Any] = schemas.load("versions.json")
    if version.startswith("$") or version not in table:
        known = known_versions()
        close = difflib.get_close_matches(version, known, n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise ReleaseError(f"unknown dataset version {version!r}.{hint} Known versions: {', '.join(known)} "
                           f"(schemas/versions.json). Pass one of them to --version.")
    entry = table[version]
    counts = entry["episodes_per_class"]
    train, test = int(counts["train"]), int(counts["test"])
    if episodes_per_class is not None:
        if isinstance(episodes_per_class, bool) or not 1 <= int(episodes_per_class) <= MAX_EPISODES_PER_CLASS:
            raise ReleaseError(f"--episodes-per-class must be an integer in [1, {MAX_EPISODES_PER_CLASS}], got "
                               f"{episodes_per_class!r}. Leave it out to use the preset of {version!r} "
                               f"({train} training and {test} test episodes per class).")
        train = test = int(episodes_per_class)
    base = int(entry["seed"]) if seed is None else seed
    if isinstance(base, bool) or not 0 <= base <= 2**32 - 1:
        raise ReleaseError(f"--seed must be an integer in [0, 4294967295], got {seed!r}. Leave it out to use "
                           f"the seed of version {version!r} ({entry['seed']}).")
    return Preset(version=version, train_per_class=train, test_per_class=test, seed=base,
                  config=str(entry.get("config", "default")), description=str(entry.get("description", "")))


def episode_seed(base: int, split: str, label: int, k: int) -> int:
    """The seed of episode ``k`` of class ``label`` in ``split`` (see the module docstring)."""
    return base * 1_000_000 + SPLIT_OFFSET[split] + label * 100_000 + k


def train_episode_id(label_name: str, k: int) -> str:
    """Training episode ids are readable: the training labels are public anyway."""
    return f"train-{label_name}-{k:04d}"


def test_episode_id(version: str, base: int, label: int, k: int) -> str:
    """An opaque test episode id (see the module docstring)."""
    return hashlib.sha256(f"hint-{version}:test:{base}:{label}:{k}".encode()).hexdigest()[:12]


def split_of(k: int, n: int) -> str:
    """Split of the ``k``-th of ``n`` training episodes of a class: 60/20/20 train/val/test by episode."""
    n_val = max(1, round(0.2 * n)) if n >= 3 else 0
    n_test = max(1, round(0.2 * n)) if n >= 2 else 0
    n_train = n - n_val - n_test
    return "train" if k < n_train else ("val" if k < n_train + n_val else "test")
