"""``README.md``: the release's data card with Hugging Face YAML front matter, so tools read it.

The front matter's ``configs`` name one config per table present: the training LiDAR and skeleton
tables and the test inputs at each noise level, so ``datasets.load_dataset(<release folder>,
"test_lidar_noise_0.05")`` loads one of them. The body is ``DATACARD.md`` unchanged. Standard
library only (the YAML is written by hand: it is a fixed shape).
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterable

import schemas

FILE_NAME = "README.md"


def configs(paths: Iterable[str]) -> list[tuple[str, str, str]]:
    """``(config name, split name, relative path)`` of every loadable table among ``paths``."""
    files = schemas.layout()["files"]
    present = set(paths)
    out = [(name, "train", files[name]) for name in ("train_lidar", "train_skeleton") if files[name] in present]
    for sigma in schemas.layout()["noise_levels"]:
        for name in ("test_lidar", "test_skeleton"):
            path = files[name].format(noise=float(sigma))
            if path in present:
                out.append((f"{name}_noise_{float(sigma):.2f}", "test", path))
    return out


def _quoted(text: str) -> str:
    return json.dumps(text)  # a JSON string is a valid YAML scalar


def readme(datacard: str, paths: Iterable[str], version: str, public: bool) -> str:
    """The README text: front matter (licence, tags, ``configs``) followed by the data card."""
    found = configs(paths)
    lines = ["---", f"pretty_name: {_quoted(f'HINT-Bench {version}' + (' (public export)' if public else ''))}",
             "license: mit", "language:", "- en", "tags:", "- robotics", "- intention-recognition", "- lidar",
             "- skeleton", "- time-series", "- synthetic", "configs:"]
    for i, (name, split, path) in enumerate(found):
        lines += [f"- config_name: {_quoted(name)}", "  data_files:", f"  - split: {split}",
                  f"    path: {_quoted(path)}"]
        if i == 0:
            lines.append("  default: true")
    lines.append("---")
    usage = ("> This README.md is the release's DATACARD.md with Hugging Face front matter. Each config is "
             "one table: `datasets.load_dataset(\"<this folder>\", \"" + (found[0][0] if found else "") +
             "\")`. The metadata for Croissant tools is in croissant.json.\n")
    body = re.sub(r"\A\s+", "", datacard)
    return "\n".join(lines) + "\n\n" + usage + "\n" + body
