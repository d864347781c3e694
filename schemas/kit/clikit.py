"""Shared command-line plumbing for the three console scripts.

Each CLI is a :class:`LazyGroup`: subcommands are named as ``"module:attribute"`` strings and
imported only when invoked (so ``--help`` stays fast and heavy libraries such as torch load
only for the commands that need them). :func:`run_cli` turns the project's error classes,
OSError and a missing optional extra into a one-paragraph message and exit code 1 (click's
usage errors keep exit 2), never a traceback.
"""

from __future__ import annotations

import functools
import importlib
import sys
from collections.abc import Callable
from typing import Any

import click

from schemas.kit.extras import MissingExtraError, explain_missing_module
from schemas.kit.suggest import did_you_mean

# errno name -> what to do about it (the rest get the generic advice)
_OS_FIXES: dict[str, str] = {
    "ENOENT": "the file or its folder does not exist: create the folder or pass another path",
    "ENOTDIR": "a part of the path is a file, not a folder: pass another path",
    "EISDIR": "the path is a folder where a file was expected: pass a file path",
    "EACCES": "you may not write or read there: choose a folder you own or fix its permissions",
    "EPERM": "you may not write or read there: choose a folder you own or fix its permissions",
    "EROFS": "that file system is read-only: write somewhere else (for example with --out)",
    "ENOSPC": "the disk is full: free some space or write to another disk (for example with --out)",
    "EDQUOT": "your disk quota is used up: free some space or write to another disk (for example with --out)",
}


def os_error_message(exc: OSError) -> str:
    """One paragraph for an OSError: the path, what the system said, and what to do."""
    import errno

    name = errno.errorcode.get(exc.errno or 0, "")
    path = exc.filename if exc.filename is not None else "a file"
    reason = exc.strerror or str(exc) or type(exc).__name__
    fix = _OS_FIXES.get(name, "check that the path exists, is writable and that the disk has room, or pass "
                              "another path with --out")
    code = f" ({name})" if name else ""
    return f"cannot read or write {path}: {reason}{code}. {fix[0].upper()}{fix[1:]}."


def describe_failure(exc: BaseException, handled: tuple[type[BaseException], ...]) -> str | None:
    """The one-paragraph message for an error the CLIs report without a traceback, or None to re-raise."""
    if isinstance(exc, (*handled, MissingExtraError)):
        return str(exc)
    if isinstance(exc, ModuleNotFoundError):
        explained = explain_missing_module(exc)
        return None if explained is None else str(explained)
    if isinstance(exc, OSError):
        return os_error_message(exc)
    return None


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
        except (*handled, OSError, ImportError) as exc:
            message = describe_failure(exc, handled)
            if message is None:
                raise
            click.echo(f"Error: {message}", err=True)
            sys.exit(1)

    return main


def reports_errors(*handled: type[BaseException]) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Decorate a command so ``handled`` errors become click's ``Error: ...`` with exit 1.

    OSError (a missing or unwritable folder, a full disk) and a missing optional extra are
    reported the same way (:func:`describe_failure`).

    Unlike :func:`run_cli`, this also applies under ``click.testing.CliRunner``, so tests see
    the same message and exit code as a user; never a traceback.
    """

    def decorate(command: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(command)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            try:
                return command(*args, **kwargs)
            except (*handled, OSError, ImportError) as exc:
                message = describe_failure(exc, handled)
                if message is None:
                    raise
                raise click.ClickException(message) from None

        return wrapper

    return decorate
