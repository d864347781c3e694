"""HINT-Bench datasets: versions, cache, download / regenerate / verify, loaders."""

__version__ = "0.1.0"
