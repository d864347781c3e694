"""The sim config refuses unknown keys, wrong types and out-of-range values, naming the key."""

from __future__ import annotations

import pytest
import yaml

from generator.config import DEFAULT_CONFIG, RANGES_FILE, config_digest, load_config
from generator.errors import ConfigError


def _write(tmp_path, data):
    path = tmp_path / "sim.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_defaults_load_and_digest_is_stable():
    a, b = load_config(), load_config()
    assert a["world"]["lab_width"] == 6.0 and a["episode"]["duration_s"] == 60.0
    assert config_digest(a) == config_digest(b)
    assert config_digest(load_config(overrides={"seeds": {"base": 7}})) != config_digest(a)


def test_partial_file_overrides_only_its_keys(tmp_path):
    config = load_config(_write(tmp_path, {"human": {"v_max": 1.2}}))
    assert config["human"]["v_max"] == 1.2
    assert config["human"]["omega_max"] == load_config()["human"]["omega_max"]


@pytest.mark.parametrize(("data", "words"), [
    ({"human": {"vmax": 1.0}}, ["unknown config key 'human.vmax'", "Did you mean 'v_max'"]),
    ({"robots": {}}, ["unknown config key 'robots'"]),
    ({"human": {"v_max": "fast"}}, ["'human.v_max'", "must be a number", "'fast'"]),
    ({"rates": {"control_hz": 10.5}}, ["'rates.control_hz'", "must be an integer"]),
    ({"human": "tall"}, ["'human'", "must be a mapping"]),
    ({"behaviours": {"adversarial": {"dropoffs": "corner"}}}, ["'behaviours.adversarial.dropoffs'", "a list"]),
])
def test_bad_key_or_type_is_refused_with_its_name(tmp_path, data, words):
    with pytest.raises(ConfigError) as info:
        load_config(_write(tmp_path, data))
    for word in words:
        assert word in str(info.value)


def test_every_declared_range_is_enforced(tmp_path):
    ranges = yaml.safe_load(RANGES_FILE.read_text())
    defaults = load_config()
    for dotted, (low, high) in ranges.items():
        section, *rest = dotted.split(".")
        value = defaults[section]
        for part in rest[:-1]:
            value = value[part]
        bad = high * 2 + 1 if high > 0 else high + 1
        if isinstance(value[rest[-1]], int) and not isinstance(value[rest[-1]], bool):
            bad = int(bad)
        data: dict = {}
        node = data
        for part in [section, *rest[:-1]]:
            node = node.setdefault(part, {})
        node[rest[-1]] = bad
        with pytest.raises(ConfigError, match=rf"'{dotted}' must be in \[") as info:
            load_config(_write(tmp_path, data))
        assert str(low) in str(info.value)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("human: [unclosed")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(bad)


def test_spawn_region_must_lie_inside_the_lab(tmp_path):
    with pytest.raises(ConfigError, match="spawn region"):
        load_config(_write(tmp_path, {"spawn": {"y_min": 9.9, "y_max": 9.5}}))
    assert DEFAULT_CONFIG.exists()
