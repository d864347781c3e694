"""``hint-data audit``: argument parsing only; the audit is :mod:`hint_data.audit` (the generator's probes)."""

from __future__ import annotations

import json
from pathlib import Path

import click

from hint_data.cli import reported


@click.command("audit")
@click.argument("data", metavar="VERSION|DIR")
@click.option("--split", type=click.Choice(["test", "val"]), default="test", show_default=True,
              help="score the probes on the test snapshots or on the validation split's trigger snapshots")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="folder for audit.json and AUDIT.md [default: results/audit-<version>-<split>]")
@click.option("--resamples", type=click.IntRange(min=0), default=None, help="bootstrap resamples (default 1000)")
@click.option("--json", "as_json", is_flag=True, help="Print audit.json instead of the table.")
@reported
def audit_command(data: str, split: str, out: Path | None, resamples: int | None, as_json: bool) -> None:
    """Audit: shortcut, summary and modality probes, the commitment probe and the latent ceiling.

    Fits each probe on the training split and scores it per trigger and at the reference
    condition (spatial 3 m + temporal 5 s, sigma 0), with 95 % clustered bootstrap intervals. In a
    world with a commitment time (3.0) it also simulates ground-truth episodes for the commitment
    probe and computes the latent ceiling. Exits 3 when a probe exceeds its world's limit (2.0:
    shortcuts 50 %, summary 92 %; 3.0: shortcuts 45 %, summary 92 %, commitment 38 %).
    """
    from hint_data.audit import audit_release, failures_text, write_audit

    result = audit_release(data, split=split, resamples=resamples)
    folder = out if out is not None else Path("results") / f"audit-{result['version']}-{split}"
    json_path, card_path = write_audit(result, folder)
    if as_json:
        click.echo(json.dumps(result, indent=2, sort_keys=True))
    else:
        click.echo(card_path.read_text(encoding="utf-8"))
        click.echo(f"Wrote {json_path} and {card_path}.")
    if not result["gate"]["passed"]:
        click.echo(f"Shortcut found on the {split} snapshots: {failures_text(result)}.", err=True)
        raise SystemExit(3)
