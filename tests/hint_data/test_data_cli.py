"""The hint-data commands through click's CliRunner: exit codes and text for good and bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from click.testing import CliRunner

from hint_data.cli import cli
from tests.hint_data.support import leftovers


def run(*args: str):
    return CliRunner().invoke(cli, list(args))


def test_list_shows_every_version():
    result = run("list")
    assert result.exit_code == 0
    lines = result.output.splitlines()
    assert lines[0].startswith("version")
    assert any(line.startswith("1.0 ") and "100/100" in line for line in lines)
    assert any(line.startswith("mini ") and "5/3" in line for line in lines)


def test_list_json_has_the_hosting_fields():
    entries = json.loads(run("list", "--json").output)
    assert [e["name"] for e in entries] == ["1.0", "2.0", "3.0", "mini"]
    assert {"mirrors", "archive_sha256", "manifest_sha256", "cache"} <= set(entries[0])


def test_info_of_an_absent_version():
    result = run("info", "1.0")
    assert result.exit_code == 0
    assert "seed 1" in result.output and ": absent" in result.output and "hint-data get 1.0" in result.output


def test_info_of_a_cached_version_verifies_it(mini_installed):
    result = run("info", "mini")
    assert result.exit_code == 0, result.output
    assert "complete" in result.output and "verified" in result.output
    assert "train/lidar.parquet:" in result.output and "snapshots:" in result.output


def test_info_unknown_version_exits_1_with_suggestion():
    result = run("info", "mnii")
    assert result.exit_code == 1
    assert "Did you mean 'mini'?" in result.output and "1.0, 2.0, 3.0, mini" in result.output


def test_verify_ok_and_damaged(mini_installed):
    assert run("verify", "mini").exit_code == 0
    path = mini_installed / "train/skeleton.parquet"
    data = bytearray(path.read_bytes())
    data[100] ^= 0xFF
    path.write_bytes(bytes(data))
    result = run("verify", str(mini_installed))
    assert result.exit_code == 1
    assert "mismatch  train/skeleton.parquet" in result.output
    assert "hint-data get mini" in result.output


def test_verify_partial_release_exits_1(mini_installed):
    (mini_installed / "manifest.json").unlink()
    result = run("verify", "mini")
    assert result.exit_code == 1 and "incomplete" in result.output and "hint-data get mini" in result.output


def test_get_regenerates_and_says_how(fake_generator, hint_data_home):
    result = run("get", "mini", "--no-progress")
    assert result.exit_code == 0, result.output
    assert f"is at {hint_data_home / 'hint-mini'}" in result.output and "regenerated" in result.output
    assert "no download mirror" in result.output  # the note (stderr, mixed into output by CliRunner)
    again = run("get", "mini", "--no-progress")
    assert again.exit_code == 0 and "found in the cache" in again.output
    assert len(fake_generator.calls) == 1


def test_get_replaces_a_corrupt_parquet(fake_generator, mini_installed):
    (mini_installed / "test/truth.parquet").write_bytes(b"PAR1 not parquet")
    result = run("get", "mini", "--no-progress")
    assert result.exit_code == 0 and "regenerated" in result.output
    assert run("verify", "mini").exit_code == 0


def test_get_unknown_version_exits_1(fake_generator, hint_data_home):
    result = run("get", "9.0", "--no-progress")
    assert result.exit_code == 1 and "unknown dataset version '9.0'" in result.output
    assert fake_generator.calls == [] and list(hint_data_home.iterdir()) == []


def test_get_failure_leaves_the_cache_clean(fake_generator, hint_data_home):
    from generator.errors import ReleaseError

    fake_generator.fail_with = ReleaseError("no space left (simulated)")
    result = run("get", "mini", "--source", "regenerate", "--no-progress")
    assert result.exit_code == 1 and "no space left" in result.output
    assert list(hint_data_home.iterdir()) == [] and leftovers(hint_data_home) == []


def test_get_usage_errors_exit_2():
    assert run("get", "mini", "--sha256", "0" * 64).exit_code == 2
    assert run("get", "mini", "--source", "regenerate", "--url", "http://x/y").exit_code == 2
    assert run("get", "mini", "--source", "ftp").exit_code == 2


def test_get_bad_sha256_and_scheme_exit_1(hint_data_home):
    result = run("get", "mini", "--url", "ftp://example.org/hint-mini.tar.gz", "--sha256", "0" * 64)
    assert result.exit_code == 1 and "http, https or file" in result.output
    result = run("get", "mini", "--url", "file:///nowhere/hint-mini.tar.gz", "--sha256", "xyz")
    assert result.exit_code == 1 and "64 hex digits" in result.output


def test_console_script_prints_no_traceback(hint_data_home):
    env = dict(os.environ, HINT_DATA_HOME=str(hint_data_home))
    proc = subprocess.run([sys.executable, "-c", "from hint_data.cli import main; main()", "verify", "nope"],
                          capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr and "unknown dataset version 'nope'" in proc.stderr


def test_help_lists_every_command_without_loading_pandas():
    code = (
        "import sys\n"
        "from hint_data.cli import cli\n"
        "try:\n"
        "    cli(['--help'], standalone_mode=False)\n"
        "finally:\n"
        "    assert 'pandas' not in sys.modules and 'pyarrow' not in sys.modules\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    for name in ("list", "info", "verify", "get", "pack", "export-public"):
        assert f"  {name} " in proc.stdout
