"""What the cache holds of a version (hint_data.status), as ``hint-data list`` and ``info`` print it."""

from __future__ import annotations

import pytest

from hint_data.errors import UnknownVersionError
from hint_data.status import cache_presence, release_status
from tests.hint_data.support import install


def test_cache_presence_tells_absent_incomplete_and_complete_apart(mini_source, hint_data_home):
    assert cache_presence("mini") == "absent"
    (hint_data_home / "hint-mini").mkdir()
    assert cache_presence("mini") == "incomplete"
    (hint_data_home / "hint-mini").rmdir()
    install(mini_source, hint_data_home)
    assert cache_presence("mini") == "complete"


def test_release_status_verifies_a_complete_copy_and_reads_its_manifest(mini_source, hint_data_home):
    status = release_status("mini")
    assert (status.cache, status.report, status.manifest) == ("absent", None, None) and status.info.name == "mini"
    install(mini_source, hint_data_home)
    status = release_status("mini")
    assert status.cache == "complete" and status.report.ok and status.manifest["version"] == "mini"
    assert status.path == hint_data_home / "hint-mini"


def test_an_unregistered_name_is_refused_unless_the_cache_holds_it(mini_source, hint_data_home):
    with pytest.raises(UnknownVersionError):
        release_status("local-build")
    install(mini_source, hint_data_home, version="local-build")
    status = release_status("local-build")
    assert status.info is None and status.path == hint_data_home / "hint-local-build"
