"""HINT-Bench datasets: versions, cache, download / regenerate / verify, loaders.

The public names below are imported on first use, so ``import hint_data`` is cheap::

    import hint_data

    hint_data.get("mini")                                   # verified copy in $HINT_DATA_HOME
    train = hint_data.load_train("mini", modality="both", split="train")
    for snap in hint_data.iter_snapshots("mini", noise=0.05, trigger_type="spatial"):
        snap["lidar"], snap["skeleton"], snap["valid"]
"""

from __future__ import annotations

from schemas.kit.lazy import lazy_exports

# public name -> "module:attribute", imported lazily by __getattr__
_LAZY: dict[str, str] = {
    "__version__": "schemas.kit.version:__version__",  # from the package metadata
    "get": "hint_data.acquire:get",
    "obtain": "hint_data.acquire:obtain",
    "verify": "hint_data.integrity:verify_release",
    "load_train": "hint_data.loaders:load_train",
    "load_test_inputs": "hint_data.loaders:load_test_inputs",
    "load_test_labels": "hint_data.loaders:load_test_labels",
    "load_truth": "hint_data.loaders:load_truth",
    "load_triggers": "hint_data.loaders:load_triggers",
    "load_snapshot": "hint_data.snapshots:load_snapshot",
    "iter_snapshots": "hint_data.snapshots:iter_snapshots",
    "export_public": "hint_data.public:export_public",
    "pack": "hint_data.public:pack",
    "open_release": "hint_data.release:open_release",
    "Release": "hint_data.release:Release",
    "data_root": "hint_data.paths:data_root",
    "versions": "hint_data.registry:versions",
    "get_version": "hint_data.registry:get_version",
    # engineer F's window tools (hint_data/windows.py, hint_data/torch_data.py)
    "causal_windows": "hint_data.windows:causal_windows",
    "WindowDataset": "hint_data.torch_data:WindowDataset",
}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_exports(__name__, _LAZY, globals())
