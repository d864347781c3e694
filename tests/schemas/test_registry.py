"""The one reader of schemas/versions.json (schemas/registry.py) and its schema, versions.schema.json."""

from __future__ import annotations

import copy
import dataclasses

import pytest

import schemas
from schemas import registry

SHIPPED = schemas.load("versions.json")
ENTRY = "mini"  # the entry the malformed documents break (any entry would do)


def broken(change):
    document = copy.deepcopy(SHIPPED)
    change(document)
    return document


def test_the_shipped_file_follows_its_schema_in_file_order():
    table = registry.parse(SHIPPED)
    assert list(table) == [k for k in SHIPPED if not k.startswith("$")]
    assert registry.default_version() in table
    assert all(isinstance(v, registry.ReleaseVersion) and v.name == k for k, v in table.items())
    assert all(registry.is_version_id(name) for name in table)


def test_the_dataclass_has_a_field_for_every_declared_field():
    declared = set(registry.field_schema()["properties"])
    assert {f.name for f in dataclasses.fields(registry.ReleaseVersion)} == declared | {"name"}


def test_optional_fields_take_the_schema_default():
    table = registry.parse(broken(lambda d: (d[ENTRY].pop("ids", None), d[ENTRY].pop("gate", None))))
    assert table[ENTRY].ids == registry.field_schema("ids")["default"]
    assert table[ENTRY].gate is registry.field_schema("gate")["default"]


def test_a_new_entry_with_the_fields_of_another_is_read():
    table = registry.parse(broken(lambda d: d.update({"9.0": {**d["2.0"], "seed": 4}})))
    assert list(table)[-1] == "9.0" and table["9.0"].seed == 4
    assert dataclasses.replace(table["9.0"], name="2.0", seed=table["2.0"].seed) == table["2.0"]


def _wrong_type(spec: dict) -> object:
    """A value of a JSON type that ``spec`` does not admit."""
    if "enum" in spec:
        return "not-one-of-them"
    kinds = spec.get("type", "string")
    kinds = [kinds] if isinstance(kinds, str) else kinds
    return 12.5 if "string" in kinds or "boolean" in kinds else "x"


FIELDS = list(registry.field_schema()["properties"])
REQUIRED = registry.field_schema()["required"]


@pytest.mark.parametrize("field", REQUIRED)
def test_each_missing_required_field_is_named_with_the_fix(field):
    with pytest.raises(registry.VersionsFileError) as err:
        registry.parse(broken(lambda d: d[ENTRY].pop(field)))
    text = str(err.value)
    assert f"entry {ENTRY!r}, field {field!r}: expected {registry.describe(registry.field_schema(field))}" in text
    assert "got nothing (the field is missing)" in text and "Add it" in text and "\n" not in text


@pytest.mark.parametrize("field", FIELDS)
def test_each_field_of_the_wrong_type_is_named_with_what_it_expects(field):
    bad = _wrong_type(registry.field_schema(field))
    with pytest.raises(registry.VersionsFileError) as err:
        registry.parse(broken(lambda d: d[ENTRY].update({field: bad})))
    text = str(err.value)
    assert text.startswith(f"schemas/versions.json, entry {ENTRY!r}, field {field!r}: expected ")
    assert f"got {bad!r}." in text and text.endswith("schemas/versions.schema.json declares every field.")


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (lambda d: d.update({"v 3": d["2.0"]}),
         ["entry 'v 3': expected a version id matching ^[A-Za-z0-9][A-Za-z0-9._-]*$", "Rename the entry, e.g. 'v3'"]),
        (lambda d: d[ENTRY].update(sed=3), [f"entry {ENTRY!r}, field 'sed'", "Did you mean 'seed'?", "Remove"]),
        (lambda d: d[ENTRY]["episodes_per_class"].update(train=0),
         ["field 'episodes_per_class.train': expected an integer in [1, 10000], got 0", "Fix it in"]),
        (lambda d: d[ENTRY]["episodes_per_class"].pop("test"), ["field 'episodes_per_class.test'", "missing"]),
        (lambda d: d[ENTRY].update(seed=-1), ["field 'seed': expected an integer in [0, 4294967295], got -1"]),
        (lambda d: d[ENTRY].update(archive_sha256="abc"),
         ["field 'archive_sha256': expected a string matching ^[0-9a-f]{64}$ or null, got 'abc'"]),
        (lambda d: d[ENTRY].update(mirrors=["ftp://x"]), ["field 'mirrors.0': expected a string matching"]),
        (lambda d: d[ENTRY].update(ids="hash"), ["field 'ids': expected one of \"keyed\", \"recipe\", got 'hash'"]),
        (lambda d: d.update({ENTRY: 3}), [f"entry {ENTRY!r}: expected an object with the fields description"]),
        (lambda d: d.update({"$default": "mnii"}), ["field '$default'", "got 'mnii'", "Did you mean 'mini'?"]),
        (lambda d: d.pop("$default"), ["field '$default'", "missing"]),
    ],
    ids=["bad-id", "unknown-field", "count-range", "count-missing", "seed-range", "sha-pattern", "mirror-scheme",
         "ids-enum", "entry-type", "default-unknown", "default-missing"],
)
def test_each_rule_of_the_schema_is_reported_with_entry_field_and_fix(change, words):
    with pytest.raises(registry.VersionsFileError) as err:
        registry.parse(broken(change))
    text = str(err.value)
    assert all(w in text for w in words), text
    assert text.startswith("schemas/versions.json") and "\n" not in text


def test_the_first_problem_in_file_order_is_shown_and_the_rest_counted():
    document = broken(lambda d: (d["2.0"].pop("seed"), d[ENTRY].update(seed="x")))
    with pytest.raises(registry.VersionsFileError) as err:
        registry.parse(document)
    assert "entry '2.0', field 'seed'" in str(err.value) and "1 more problem(s)" in str(err.value)


def test_the_reader_serves_the_generator_and_hint_data_alike():
    import hint_data
    from generator.release.versions import known_versions, preset

    table = hint_data.versions()
    assert known_versions() == sorted(table)
    for name, info in table.items():
        assert preset(name) == info  # one dataclass: the preset is the registry entry


def test_an_entry_added_or_removed_is_seen_by_both_packages(versions_document):
    import hint_data
    from generator.errors import ReleaseError
    from generator.release.versions import preset
    from hint_data.errors import UnknownVersionError

    versions_document(broken(lambda d: (d.update({"9.9": {**d["2.0"], "seed": 99}}), d.pop("1.0"))))
    assert preset("9.9").seed == hint_data.get_version("9.9").seed == 99
    assert preset("9.9", episodes_per_class=2).train_per_class == 2
    with pytest.raises(ReleaseError, match=r"unknown dataset version '1\.0'"):
        preset("1.0")
    with pytest.raises(UnknownVersionError, match=r"unknown dataset version '1\.0'"):
        hint_data.get_version("1.0")


def test_a_malformed_file_is_one_paragraph_in_each_package_error_class(versions_document):
    import hint_data
    from generator.errors import ReleaseError
    from generator.release.versions import preset
    from hint_data.errors import DataError

    versions_document(broken(lambda d: d[ENTRY].update(seed="x")))
    with pytest.raises(ReleaseError) as gen:
        preset("2.0")
    with pytest.raises(DataError) as data:
        hint_data.get_version("2.0")
    assert str(gen.value) == str(data.value)
    assert f"entry {ENTRY!r}, field 'seed': expected an integer" in str(gen.value)
