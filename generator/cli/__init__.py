"""``hint-gen``: train and evaluate the behaviour agents, render episodes, write dataset releases.

One module per command group, all in this package: ``agents`` (``hint-gen agents train|eval|plot``),
``render`` and ``dataset``; each only parses arguments and calls the library. Commands import their
heavy dependencies (pymunk, stable-baselines3, torch) inside the command function so that
``hint-gen --help`` stays fast.
"""

from __future__ import annotations

import click

from generator.errors import GeneratorError
from schemas.kit.clikit import run_cli


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="hint-bench")
def cli() -> None:
    """Simulate the HINT-Bench lab: behaviour agents, episodes, datasets."""


main = run_cli(cli, (GeneratorError,))
"""Console-script entry point: project errors become one paragraph and exit code 1 (the shared CLI kit)."""

from generator.cli.agents import agents  # noqa: E402  (click commands; heavy imports happen inside them)
from generator.cli.dataset import dataset  # noqa: E402  (the writer is imported inside the command)
from generator.cli.render import render_command  # noqa: E402

cli.add_command(agents)
cli.add_command(render_command)
cli.add_command(dataset)
