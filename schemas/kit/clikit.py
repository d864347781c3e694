"""Shared command-line plumbing for the three console scripts.

Each CLI is a :class:`LazyGroup`: subcommands are named as ``"module:attribute"`` strings and
imported only when invoked (so ``--help`` stays fast and heavy libraries such as torch load
only for the commands that need them). :func:`run_cli` turns the project's error classes into
a one-paragraph message and exit code 1 (click's usage errors keep exit 2), never a traceback.
"""

from __future__ import annotations

import functools
import importlib
import sys
from collections.abc import Callable
from typing import Any

import click

from schemas.kit.suggest import did_you_mean


class LazyGroup(click.Group):
    """A click group whose subcommands are imported on first use."""

    def __init__(self, *args, lazy_subcommands: dict[str, str] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.lazy_subcommands = dict(lazy_subcommands or {})

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(set(super().list_commands(ctx)) | set(self.lazy_subcommands))

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name in self.lazy_subcommands:
            module_name, attribute = self.lazy_subcommands[cmd_name].split(":")
            return getattr(importlib.import_module(module_name), attribute)
        return super().get_command(ctx, cmd_name)

    def resolve_command(self, ctx: click.Context, args: list[str]):
        name = args[0] if args else ""
        if name and not name.startswith("-") and self.get_command(ctx, name) is None:
            known = self.list_commands(ctx)
            hint = did_you_mean(name, known)
            ctx.fail(f"No such command {name!r}.{hint} Known commands: {', '.join(known)}.")
        return super().resolve_command(ctx, args)


def run_cli(group: click.Group, handled: tuple[type[BaseException], ...]) -> Callable[[], None]:
    """Return a ``main()`` that runs ``group`` and reports ``handled`` errors without a traceback."""

    def main() -> None:
        try:
            group.main(standalone_mode=False)
        except click.exceptions.Abort:
            click.echo("Aborted.", err=True)
            sys.exit(130)
        except click.ClickException as exc:
            exc.show()
            sys.exit(exc.exit_code)
        except click.exceptions.Exit as exc:
            sys.exit(exc.exit_code)
        except KeyboardInterrupt:
            click.echo("Interrupted: nothing was left half-written (temporary files are removed).", err=True)
            sys.exit(130)
        except handled as exc:
            click.echo(f"Error: {exc}", err=True)
            sys.exit(1)

    return main


def reports_errors(*handled: type[BaseException]) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Decorate a command so ``handled`` errors become click's ``Error: ...`` with exit 1.

    Unlike :func:`run_cli`, this also applies under ``click.testing.CliRunner``, so tests see
    the same message and exit code as a user; never a traceback.
    """

    def decorate(command: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(command)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            try:
                return command(*args, **kwargs)
            except handled as exc:
                raise click.ClickException(str(exc)) from None

        return wrapper

    return decorate
