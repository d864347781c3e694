"""Shared fixtures. Every test gets its own data root so nothing touches the user's cache."""

from __future__ import annotations

import pytest

# The files that take longest (docs/benchmarks.md, "Test suite"), longest first. They start first, so
# that the two processes of `make test` (pytest-xdist, --dist loadfile: a file's tests share one
# process and its module fixtures) finish together instead of one of them starting a long file last;
# the other files follow in collection order. Only the order changes; a name not found changes nothing
# (tests/test_layout.py checks they exist).
LONGEST_FIRST: tuple[str, ...] = (
    "tests/test_install.py",
    "tests/hint_eval/test_runner.py",
    "tests/generator/test_agents.py",
    "tests/baselines/test_baselines.py",
    "tests/hint_data/test_audit.py",
    "tests/hint_eval/test_board.py",
    "tests/test_safe_defaults.py",
    "tests/generator/test_release_gate.py",
)


def pytest_collection_modifyitems(config, items):
    """Run the files of :data:`LONGEST_FIRST` first, keeping every file's tests together and in order."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(rank)))  # a stable sort


@pytest.fixture(autouse=True)
def hint_data_home(tmp_path_factory, monkeypatch):
    """Point HINT_DATA_HOME at a fresh temporary folder for each test."""
    root = tmp_path_factory.mktemp("hint-data-home")
    monkeypatch.setenv("HINT_DATA_HOME", str(root))
    return root


@pytest.fixture(scope="session")
def fake_release(tmp_path_factory):
    """A small synthetic release ``hint-fake`` (hint_data.synthetic.make_release); returns its folder.

    Tests that need it installed in the data root copy or symlink it under HINT_DATA_HOME.
    """
    from hint_data.synthetic import make_release

    return make_release(tmp_path_factory.mktemp("fake-release"), version="fake")


@pytest.fixture
def one_torch_thread():
    """One torch thread for the test (small batches on a shared 2-core machine), the previous count restored."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def versions_document(monkeypatch):
    """Make the one versions reader (schemas.registry) read a document of the test's own for the test.

    Returns ``use(document)``: from then on the generator's presets and hint_data's registry both
    see ``document`` (a parsed versions.json, checked by the schema as the file would be). Undone
    after the test.
    """
    import copy

    from schemas import registry

    def use(document):
        document = copy.deepcopy(document)
        monkeypatch.setattr(registry, "table", lambda: registry.parse(document))

    return use
