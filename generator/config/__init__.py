"""Load and validate the simulation config (``sim_params.yaml``).

The shipped ``sim_params.yaml`` is both the defaults and the declaration of what a config may
contain: a user file may override any subset of its keys. A key it does not declare, a value of
another type, or a number outside the range in ``ranges.yaml`` raises :class:`ConfigError` naming
the key, what was expected and how to fix it.
"""

from __future__ import annotations

import copy
import hashlib
import json
from pathlib import Path
from typing import Any

import yaml

from generator.errors import ConfigError
from schemas.kit.suggest import did_you_mean

CONFIG_DIR = Path(__file__).resolve().parent
DEFAULT_CONFIG = CONFIG_DIR / "sim_params.yaml"
RANGES_FILE = CONFIG_DIR / "ranges.yaml"
DEFAULT_WORLD = "default"

# Keys added to sim_params.yaml after release 1.0 (dotted paths; a section name covers the whole
# section). At their default they are left out of the digest, so a config that uses none of them
# keeps the digest release 1.0 was built with, and 1.0 regenerates byte for byte.
ADDED_AFTER_1_0: tuple[str, ...] = (
    "human.preferred_speed_min", "human.preferred_speed_max",
    "behaviours.neutral.waypoints_behind_robot", "behaviours.neutral.behind_margin",
    "behaviours.neutral.near_robot_share", "behaviours.neutral.near_robot_min", "behaviours.neutral.near_robot_max",
    "behaviours.route", "behaviours.pause", "behaviours.collaborative.brake",
    "sensors.camera.torso_needs_visibility", "sensors.camera.pan_follows_track", "sensors.camera.pan_limit_deg",
    "sensors.camera.pan_rate_deg_s",
    # the 3.0 world (one controller, commitment, a layout drawn per episode, per-person gaze rates)
    "robot.x_jitter", "robot.y_jitter", "robot.yaw_jitter", "behaviours.controller",
    "behaviours.collaborative.approach_jitter_along", "behaviours.collaborative.approach_jitter_lateral",
    "behaviours.collaborative.keep_out", "behaviours.collaborative.glance_rate_mean",
    "behaviours.adversarial.dropoff_jitter_x", "behaviours.adversarial.dropoff_jitter_y",
    "behaviours.adversarial.dropoff_wall_margin", "behaviours.adversarial.glance_rate_mean",
    "behaviours.neutral.keep_out", "behaviours.neutral.glance_rate_mean",
    "behaviours.commit", "behaviours.gaze", "sensors.cues.glance_rate_per_s.route",
    "sensors.camera.estimator", "sensors.cues.head_lag_s", "sensors.cues.per_person_glances",
    "sensors.cues.glance_min_s", "sensors.cues.glance_max_s", "sensors.cues.anticipation",
)
CONTROLLERS = ("per_intent", "shared")
COMMIT_MODES = ("route", "time")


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
                hint = did_you_mean(name, default)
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
    pairs = [("human.preferred_speed", config["human"]["preferred_speed_min"], config["human"]["preferred_speed_max"]),
             ("behaviours.route.via", config["behaviours"]["route"]["via_min"],
              config["behaviours"]["route"]["via_max"]),
             ("behaviours.pause", config["behaviours"]["pause"]["min_s"], config["behaviours"]["pause"]["max_s"]),
             ("behaviours.neutral.near_robot", config["behaviours"]["neutral"]["near_robot_min"],
              config["behaviours"]["neutral"]["near_robot_max"]),
             ("behaviours.commit.time", config["behaviours"]["commit"]["time_min_s"],
              config["behaviours"]["commit"]["time_max_s"]),
             ("sensors.cues.glance", config["sensors"]["cues"]["glance_min_s"],
              config["sensors"]["cues"]["glance_max_s"]),
             ("sensors.cues.anticipation.lead", config["sensors"]["cues"]["anticipation"]["lead_min_s"],
              config["sensors"]["cues"]["anticipation"]["lead_max_s"])]
    for name, low, high in pairs:
        if low > high:
            raise ConfigError(f"config keys {name}_min / _max: min must not exceed max, got {low} > {high}.")
    for key, value, allowed in (("behaviours.controller", config["behaviours"]["controller"], CONTROLLERS),
                                ("behaviours.commit.mode", config["behaviours"]["commit"]["mode"], COMMIT_MODES)):
        if value not in allowed:
            hint = did_you_mean(value, allowed)
            raise ConfigError(f"config key {key} must be one of {', '.join(allowed)}, got {value!r}.{hint}")
    if config["behaviours"]["commit"]["mode"] == "time" and config["behaviours"]["controller"] != "shared":
        raise ConfigError("config key behaviours.commit.mode is 'time', which needs behaviours.controller: shared "
                          "(a drawn commitment time switches the one controller's goal); set both, or use "
                          "commit mode 'route'.")
    region = config["behaviours"]["route"]["via_region"]
    if (len(region) != 4 or not all(isinstance(v, (int, float)) for v in region)
            or not (0 <= region[0] < region[1] <= world["lab_width"]
                    and 0 <= region[2] < region[3] <= world["lab_length"])):
        raise ConfigError(f"config key behaviours.route.via_region must be [x_min, x_max, y_min, y_max] inside the "
                          f"{world['lab_width']} x {world['lab_length']} m lab with min < max, got {region!r}.")
    if not (0 < spawn["x_min"] < spawn["x_max"] < world["lab_width"]
            and 0 < spawn["y_min"] < spawn["y_max"] < world["lab_length"]):
        raise ConfigError("config keys spawn.*: the spawn region must lie inside the lab with min < max; "
                          f"got x [{spawn['x_min']}, {spawn['x_max']}], y [{spawn['y_min']}, {spawn['y_max']}] "
                          f"in a {world['lab_width']} x {world['lab_length']} m lab.")


def world_names() -> list[str]:
    """The worlds a release preset may name: ``default`` and every ``sim_params-<name>.yaml``."""
    prefix = "sim_params-"
    return [DEFAULT_WORLD, *sorted(p.stem[len(prefix):] for p in CONFIG_DIR.glob(f"{prefix}*.yaml"))]


def world_config_path(world: str) -> Path | None:
    """The override file of ``world`` (None for the defaults); an unknown world raises :class:`ConfigError`."""
    if world == DEFAULT_WORLD:
        return None
    path = CONFIG_DIR / f"sim_params-{world}.yaml"
    if not path.is_file():
        known = world_names()
        hint = did_you_mean(world, known)
        raise ConfigError(f"unknown world config {world!r}: there is no {path}.{hint} Known worlds: "
                          f"{', '.join(known)}. Fix the preset's 'config' in schemas/versions.json or pass one of "
                          f"them.")
    return path


def load_world(world: str = DEFAULT_WORLD, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """The validated config of a named world: the defaults with ``sim_params-<world>.yaml`` on top."""
    return load_config(world_config_path(world), overrides)


def _digest_view(config: dict[str, Any]) -> dict[str, Any]:
    """``config`` without the keys of :data:`ADDED_AFTER_1_0` that are at their default value."""
    if not ADDED_AFTER_1_0:
        return config
    defaults = _read_yaml(DEFAULT_CONFIG)
    view = copy.deepcopy(config)
    for dotted in ADDED_AFTER_1_0:
        *parents, leaf = dotted.split(".")
        node, default = view, defaults
        for part in parents:
            node, default = node.get(part, {}), default.get(part, {})
        if leaf in node and leaf in default and node[leaf] == default[leaf]:
            del node[leaf]
    return view


def config_digest(config: dict[str, Any]) -> str:
    """sha256 of the config's canonical JSON; stamped into every artifact made from it.

    Keys added after release 1.0 count only when they differ from their default (see
    :data:`ADDED_AFTER_1_0`), so older releases keep their digests.
    """
    canonical = json.dumps(_digest_view(config), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()
