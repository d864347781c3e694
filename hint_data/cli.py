"""``hint-data``: list, get, verify, pack and export the versioned HINT-Bench releases.

This module only declares the command group; each subcommand lives beside the library code
it calls and is imported lazily (see :class:`schemas.kit.clikit.LazyGroup`).
"""

from __future__ import annotations

import click

from hint_data.errors import DataError
from schemas.kit.clikit import LazyGroup, run_cli

# name -> "module:click_command"; add an entry when a command works end to end.
COMMANDS: dict[str, str] = {
    "list": "hint_data.commands:list_command",
    "info": "hint_data.commands:info_command",
    "verify": "hint_data.commands:verify_command",
    "get": "hint_data.commands:get_command",
    "pack": "hint_data.commands:pack_command",
    "export-public": "hint_data.commands:export_public_command",
    "audit": "hint_data.commands:audit_command",
}


@click.group(cls=LazyGroup, lazy_subcommands=COMMANDS, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="hint-bench")
def cli() -> None:
    """Get, verify and inspect HINT-Bench dataset releases.

    Data lives under $HINT_DATA_HOME (default: the user data folder).
    """


main = run_cli(cli, (DataError,))
