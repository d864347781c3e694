"""Load and validate the simulation config (``sim_params.yaml``).

The shipped ``sim_params.yaml`` is both the defaults and the declaration of what a config may
contain: a user file may override any subset of its keys. A key it does not declare, a value of
another type, or a number outside the range in ``ranges.yaml`` raises :class:`ConfigError` naming
the key, what was expected and how to fix it.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import json
from pathlib import Path
from typing import Any

import yaml

from generator.errors import ConfigError

CONFIG_DIR = Path(__file__).resolve().parent
DEFAULT_CONFIG = CONFIG_DIR / "sim_params.yaml"
RANGES_FILE = CONFIG_DIR / "ranges.yaml"


def _read_yaml(path: Path) -> Any:
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"config file {path} does not exist. Pass the path of a YAML file, "
                          f"or leave the option out to use the defaults in {DEFAULT_CONFIG}.") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"config file {path} is not valid YAML ({exc}). Fix the syntax; "
                          f"{DEFAULT_CONFIG} shows the expected layout.") from None


def _type_name(value: Any) -> str:
    return {bool: "a boolean", int: "an integer", float: "a number", str: "a string",
            list: "a list", dict: "a mapping"}.get(type(value), type(value).__name__)


def _merge(default: Any, override: Any, key: str, ranges: dict[str, list[float]], source: str) -> Any:
    if isinstance(default, dict):
        if not isinstance(override, dict):
            raise ConfigError(f"{source}: key {key or '<top level>'!r} must be a mapping, got {override!r}. "
                              f"See {DEFAULT_CONFIG} for its keys.")
        merged = copy.deepcopy(default)
        for name, value in override.items():
            dotted = f"{key}.{name}" if key else str(name)
            if name not in default:
                close = difflib.get_close_matches(str(name), [str(k) for k in default], n=1)
                hint = f" Did you mean {close[0]!r}?" if close else ""
                known = ", ".join(str(k) for k in default)
                raise ConfigError(f"{source}: unknown config key {dotted!r}.{hint} Known keys here: {known}. "
                                  f"Remove or rename it.")
            merged[name] = _merge(default[name], value, dotted, ranges, source)
        return merged
    numeric = (int, float)
    if isinstance(default, bool) or not isinstance(default, numeric):
        if type(override) is not type(default) and not (isinstance(default, list) and isinstance(override, list)):
            raise ConfigError(f"{source}: config key {key!r} must be {_type_name(default)}, got {override!r}.")
        return copy.deepcopy(override)
    if isinstance(override, bool) or not isinstance(override, numeric):
        raise ConfigError(f"{source}: config key {key!r} must be {_type_name(default)}, got {override!r}.")
    if isinstance(default, int) and not isinstance(override, int):
        raise ConfigError(f"{source}: config key {key!r} must be an integer, got {override!r}.")
    if key in ranges:
        low, high = ranges[key]
        if not low <= override <= high:
            raise ConfigError(f"{source}: config key {key!r} must be in [{low}, {high}], got {override!r}. "
                              f"The default is {default!r}.")
    return override


def load_config(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Return the validated config: the defaults, updated by the YAML file ``path`` and ``overrides``."""
    defaults = _read_yaml(DEFAULT_CONFIG)
    ranges = _read_yaml(RANGES_FILE) or {}
    config = _merge(defaults, defaults, "", ranges, str(DEFAULT_CONFIG))
    if path is not None:
        user = _read_yaml(Path(path)) or {}
        config = _merge(defaults, user, "", ranges, str(path))
    if overrides:
        config = _merge(config, overrides, "", ranges, "overrides")
    _check_consistency(config)
    return config


def _check_consistency(config: dict[str, Any]) -> None:
    spawn, world = config["spawn"], config["world"]
    if not (0 < spawn["x_min"] < spawn["x_max"] < world["lab_width"]
            and 0 < spawn["y_min"] < spawn["y_max"] < world["lab_length"]):
        raise ConfigError("config keys spawn.*: the spawn region must lie inside the lab with min < max; "
                          f"got x [{spawn['x_min']}, {spawn['x_max']}], y [{spawn['y_min']}, {spawn['y_max']}] "
                          f"in a {world['lab_width']} x {world['lab_length']} m lab.")


def config_digest(config: dict[str, Any]) -> str:
    """sha256 of the config's canonical JSON; stamped into every artifact made from it."""
    canonical = json.dumps(config, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()
