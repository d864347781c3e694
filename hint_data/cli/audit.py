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
    """Shortcut audit: presence, position, speed and metadata probes and a small-model ceiling.

    Fits each probe on the training split and scores it per trigger and at the reference
    condition (spatial 3 m + temporal 5 s, sigma 0), with 95 % clustered bootstrap intervals.
    Exits 3 when a probe exceeds its limit (shortcuts 50 %, ceiling 92 %).
    """
    from hint_data.audit import audit_release, write_audit

    result = audit_release(data, split=split, resamples=resamples)
    folder = out if out is not None else Path("results") / f"audit-{result['version']}-{split}"
    json_path, card_path = write_audit(result, folder)
    if as_json:
        click.echo(json.dumps(result, indent=2, sort_keys=True))
    else:
        click.echo(card_path.read_text(encoding="utf-8"))
        click.echo(f"Wrote {json_path} and {card_path}.")
    if not result["gate"]["passed"]:
        failed = ", ".join(f"{f['probe']} {100 * f['accuracy']:.1f} % > {100 * f['limit']:.0f} %"
                           for f in result["gate"]["failures"])
        click.echo(f"Shortcut found at the reference condition on the {split} snapshots: {failed}.", err=True)
        raise SystemExit(3)
