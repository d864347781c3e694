"""``hint-data``: list, get, verify, pack and export the versioned HINT-Bench releases.

This module only declares the command group; the subcommands live in this package, ``releases``
(list, info, verify, get, pack, export-public) and ``audit``, and are imported lazily (see
:class:`schemas.kit.clikit.LazyGroup`). Each only parses arguments and calls the library.
"""

from __future__ import annotations

import click

from hint_data.errors import DataError
from schemas.kit.clikit import LazyGroup, reports_errors, run_cli

reported = reports_errors(DataError)
"""Every command reports a DataError as one paragraph and exit 1 (usage errors exit 2)."""

# name -> "module:click_command"; add an entry when a command works end to end.
COMMANDS: dict[str, str] = {
    "list": "hint_data.cli.releases:list_command",
    "info": "hint_data.cli.releases:info_command",
    "verify": "hint_data.cli.releases:verify_command",
    "get": "hint_data.cli.releases:get_command",
    "pack": "hint_data.cli.releases:pack_command",
    "export-public": "hint_data.cli.releases:export_public_command",
    "audit": "hint_data.cli.audit:audit_command",
}


@click.group(cls=LazyGroup, lazy_subcommands=COMMANDS, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="hint-bench")
def cli() -> None:
    """Get, verify and inspect HINT-Bench dataset releases.

    Data lives under $HINT_DATA_HOME (default: the user data folder).
    """


main = run_cli(cli, (DataError,))
