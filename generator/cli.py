"""``hint-gen``: train and evaluate the behaviour agents, render episodes, write dataset releases.

Commands import their heavy dependencies (pymunk, stable-baselines3, torch) inside the command
function so that ``hint-gen --help`` stays fast.
"""

from __future__ import annotations

import sys

import click

from generator.errors import GeneratorError


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="hint-bench")
def cli() -> None:
    """Simulate the HINT-Bench lab: behaviour agents, episodes, datasets."""


def main() -> None:
    """Console-script entry point: project errors become one paragraph and exit code 1."""
    try:
        cli.main(standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("Aborted.", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except KeyboardInterrupt:
        click.echo("Interrupted: nothing was left half-written.", err=True)
        sys.exit(130)
    except GeneratorError as exc:
        click.echo(f"Error: {exc}", err=True)
        sys.exit(1)


from generator.agents.cli import agents  # noqa: E402  (click commands; heavy imports happen inside them)
from generator.render_cli import render_command  # noqa: E402

cli.add_command(agents)
cli.add_command(render_command)

from generator.release.cli import dataset  # noqa: E402  (the writer is imported inside the command)

cli.add_command(dataset)
