"""The shared helpers of schemas/kit (used by generator, hint_data and hint_eval alike)."""

from __future__ import annotations

from schemas.kit.suggest import did_you_mean


def test_did_you_mean_names_the_closest_choice_or_nothing():
    assert did_you_mean("colaborative", ["adversarial", "collaborative", "neutral"]) == " Did you mean 'collaborative'?"
    assert did_you_mean("xyz", ["adversarial", "collaborative", "neutral"]) == ""
    assert did_you_mean(1.1, [1.0, "mini"], cutoff=0.4) == " Did you mean '1.0'?"


def test_every_package_reports_the_one_version_of_pyproject():
    import tomllib
    from pathlib import Path

    import generator
    import hint_data
    import hint_eval
    from hint_eval.scoring.results import toolkit_version
    from schemas.kit.version import package_version

    written = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())["project"]["version"]
    assert package_version() == written
    assert generator.__version__ == hint_data.__version__ == hint_eval.__version__ == toolkit_version() == written


def test_sha256_of_a_file_streams_to_the_digest_of_its_bytes(tmp_path):
    from schemas.kit.sha256 import sha256_bytes, sha256_file

    assert sha256_bytes(b"abc") == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"  # FIPS 180-2
    data = bytes(range(256)) * 5000  # larger than one read buffer
    (tmp_path / "blob").write_bytes(data)
    assert sha256_file(tmp_path / "blob") == sha256_file(str(tmp_path / "blob")) == sha256_bytes(data)
