"""``hint-eval describe``, ``validate`` and ``score``: argument parsing only; the work is in the library."""

from __future__ import annotations

from pathlib import Path

import click

from hint_data.registry import DEFAULT_VERSION
from hint_eval.errors import HANDLED_ERRORS
from schemas.kit.clikit import reports_errors

_DATA = click.option("--data", default=DEFAULT_VERSION, show_default=True,
                     help="Dataset version (looked up under $HINT_DATA_HOME) or a release folder.")
_META = click.option("--meta", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
                     help="meta.json to use (default: meta.json beside SUBMISSION, if any).")
SLICE_NAMES = ("commitment", "pause", "speed", "layout")
"""The names ``--by`` accepts (hint_eval.scoring.slices.SLICES, listed here so --help needs no numpy import)."""
_SUBMISSION = click.argument("submission", type=click.Path(exists=True, dir_okay=False, path_type=Path))


# Every hint-eval command reports the project's errors as one paragraph and exit 1.
reported = reports_errors(*HANDLED_ERRORS)


@click.command("describe")
@_DATA
@reported
def describe_command(data: str) -> None:
    """Print the columns, row counts and an example of a valid submission."""
    from hint_eval.submission.describe import describe

    click.echo(describe(data))


@click.command("validate")
@_SUBMISSION
@_META
@_DATA
@click.option("--max-problems", type=click.IntRange(min=1), default=50, show_default=True,
              help="How many problems to list (the rest are counted).")
@click.option("--public", is_flag=True,
              help="Check as the hidden-label board does: only against what the public export holds (every frame "
                   "of every test episode at each submitted noise level; no message about triggers).")
@reported
def validate_command(submission: Path, meta: Path | None, data: str, max_problems: int, public: bool) -> None:
    """Check SUBMISSION (.csv, .csv.gz or .parquet) against the schema and the dataset; exit 1 if invalid."""
    from hint_eval.submission.validation import validate

    report = validate(submission, data=data, meta=meta, cap=max_problems, public=public)
    click.echo(report.summary())


@click.command("score")
@_SUBMISSION
@_META
@_DATA
@click.option("--out", type=click.Path(dir_okay=False, path_type=Path), default=Path("results/summary.csv"),
              show_default=True, help="Summary CSV to write (a JSON with the same stem goes beside it).")
@click.option("--bootstrap", type=click.IntRange(min=0), default=1000, show_default=True,
              help="Bootstrap resamples over episodes for the 95% intervals (0: no intervals).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the bootstrap resamples.")
@click.option("--model", default=None, help="Model name in the results (default: meta.json model, else file name).")
@click.option("--by", "by", multiple=True, type=click.Choice(SLICE_NAMES),
              help="Scenario slice from the release's private truth (repeatable): accuracy and accuracy AUC per "
                   "commitment-time tercile, pause near the trigger, walking-speed tercile or layout draw, written "
                   "to <out stem>.slices.csv.")
@reported
def score_command(submission: Path, meta: Path | None, data: str, out: Path, bootstrap: int, seed: int,
                  model: str | None, by: tuple[str, ...]) -> None:
    """Validate SUBMISSION, compute every metric with bootstrap intervals and write the summary CSV and JSON."""
    from hint_eval.scoring.results import slices_path
    from hint_eval.scoring.score import score

    results = score(submission, data=data, meta=meta, bootstrap=bootstrap, seed=seed, model=model, by=by or None)
    written = results.write(out)
    click.echo(results.table())
    files = [written, written.with_suffix(".json"), *([slices_path(written)] if by else [])]
    click.echo(f"wrote {', '.join(map(str, files[:-1]))} and {files[-1]}")
