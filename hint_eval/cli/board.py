"""``hint-eval serve``, ``team add|list|revoke``, ``submit`` and ``board reveal|add-baselines``: argument parsing only.

The work is in :mod:`hint_eval.board`; its dependencies (the ``board`` extra) load only when
one of these commands runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

import click

from hint_eval.board.isolation import DEFAULT_JOB_MEMORY_MB, DEFAULT_JOB_TIMEOUT_S
from hint_eval.errors import HANDLED_ERRORS
from schemas.kit.clikit import reports_errors

reported = reports_errors(*HANDLED_ERRORS)
_DB = click.option("--db", default="board.sqlite3", show_default=True,
                   help="Board database: a SQLite file path or a URL such as postgresql://user:pw@host/board.")


def _factory(db: str):
    try:
        from hint_eval.board.db import make_engine, sessions
    except ImportError as exc:
        from hint_eval.board.errors import missing_extra

        raise missing_extra(exc) from None
    return sessions(make_engine(db))


@click.command("serve")
@click.option("--data", required=True,
              help="The private scoring bundle: the host's full release (a version under $HINT_DATA_HOME or a "
                   "folder), with test labels.")
@_DB
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Address to listen on; anything but loopback also needs --public.")
@click.option("--public", is_flag=True,
              help="Allow a --host other machines can reach (put a TLS proxy in front: docs/leaderboard.md).")
@click.option("--port", type=click.IntRange(0, 65535), default=8000, show_default=True,
              help="Port to listen on (0: any free port; the first line printed names it).")
@click.option("--storage", type=click.Path(file_okay=False, path_type=Path), default=Path("board-storage"),
              show_default=True, help="Folder for uploads and results.")
@click.option("--daily-limit", type=click.IntRange(min=1), default=5, show_default=True,
              help="Submissions per team per UTC day.")
@click.option("--max-upload-mb", type=click.FloatRange(min=0.001), default=300.0, show_default=True,
              help="Largest predictions file accepted, in MiB.")
@click.option("--storage-quota-mb", type=click.FloatRange(min=0.001), default=10240.0, show_default=True,
              help="Most MiB of uploads the board stores in all; an upload that would pass it gets 507.")
@click.option("--workers", type=click.IntRange(min=1), default=2, show_default=True,
              help="Jobs that validate and score at once (each in a process of its own).")
@click.option("--bootstrap", type=click.IntRange(min=0), default=1000, show_default=True,
              help="Bootstrap resamples over episodes for the 95% intervals.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the bootstrap resamples.")
@click.option("--job-memory-mb", type=click.IntRange(min=64), default=DEFAULT_JOB_MEMORY_MB, show_default=True,
              help="Most memory (resident, MB) one validation or scoring job may use; a job over it is stopped and "
                   "the submission marked invalid, naming the limit.")
@click.option("--job-timeout-s", type=click.FloatRange(min=1), default=DEFAULT_JOB_TIMEOUT_S, show_default=True,
              help="Most wall-clock seconds one job may run; a job over it is stopped and the submission marked "
                   "invalid, naming the limit.")
@click.option("--hold-s", type=click.FloatRange(min=0), default=0.0, hidden=True,
              help="Tests only: wait this long in the worker before scoring each submission.")
@reported
def serve_command(data: str, db: str, host: str, public: bool, port: int, storage: Path, daily_limit: int,
                  max_upload_mb: float, storage_quota_mb: float, workers: int, bootstrap: int, seed: int,
                  job_memory_mb: int, job_timeout_s: float, hold_s: float) -> None:
    """Run the hidden-label board (HTTP API and page) for one release; see docs/leaderboard.md."""
    from hint_eval.board.server import ServeOptions, host_problem, serve

    if (problem := host_problem(host, public)) is not None:
        raise click.UsageError(problem)
    serve(ServeOptions(data=data, db=db, host=host, port=port, storage=storage, daily_limit=daily_limit,
                       max_upload_mb=max_upload_mb, storage_quota_mb=storage_quota_mb, public=public,
                       workers=workers, bootstrap=bootstrap, seed=seed, job_memory_mb=job_memory_mb,
                       job_timeout_s=job_timeout_s, hold_s=hold_s))


@click.group("team")
def team_group() -> None:
    """Add, list and revoke the board's teams."""


@team_group.command("add")
@click.argument("name")
@_DB
@reported
def team_add(name: str, db: str) -> None:
    """Create team NAME; its token is printed once, on the last line (only its hash is stored)."""
    from hint_eval.board.auth import add_team

    token = add_team(_factory(db), name)
    click.echo(f"team {name!r} added. Its token (shown once; give it to the team, it goes in "
               "'hint-eval submit --token'):")
    click.echo(token)


@team_group.command("list")
@_DB
@reported
def team_list(db: str) -> None:
    """List the teams, when they were added, whether revoked, and their submissions."""
    from hint_eval.board.auth import list_teams

    teams = list_teams(_factory(db))
    if not teams:
        click.echo("no teams yet: add one with 'hint-eval team add NAME'")
        return
    click.echo(f"{'team':<24}{'added (UTC)':<22}{'status':<10}submissions")
    for t in teams:
        status = "revoked" if t.revoked_at else "active"
        click.echo(f"{t.name:<24}{t.created_at:%Y-%m-%d %H:%M:%S}   {status:<10}{t.submissions}")


@team_group.command("revoke")
@click.argument("name")
@_DB
@reported
def team_revoke(name: str, db: str) -> None:
    """Revoke team NAME's token (its requests get 401; its scored submissions stay on the board)."""
    from hint_eval.board.auth import revoke_team

    revoke_team(_factory(db), name)
    click.echo(f"team {name!r} revoked")


@click.command("submit")
@click.argument("file", required=False, type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--server", required=True, help="The board's URL, e.g. http://127.0.0.1:8000.")
@click.option("--token", required=True, envvar="HINT_BOARD_TOKEN", show_envvar=True, help="Your team's token.")
@click.option("--meta", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              help="meta.json to send (default: meta.json beside FILE, if any).")
@click.option("--wait", is_flag=True, help="Wait until it is scored; print the public score (exit 0) or the "
                                           "problems (exit 1).")
@click.option("--timeout", "timeout_s", type=click.FloatRange(min=1), default=3600.0, show_default=True,
              help="With --wait: give up waiting after this many seconds.")
@click.option("--retries", type=click.IntRange(min=0), default=5, show_default=True,
              help="Tries again after a dropped connection or a server error.")
@click.option("--final", "final_id", metavar="ID", default=None,
              help="Instead of uploading: mark submission ID final for the private ranking (at most two per team; "
                   "with none marked, the team's best public submission counts).")
@click.option("--unfinal", "unfinal_id", metavar="ID", default=None, help="Instead of uploading: unmark submission ID.")
@reported
def submit_command(file: Path | None, server: str, token: str, meta: Path | None, wait: bool, timeout_s: float,
                   retries: int, final_id: str | None, unfinal_id: str | None) -> None:
    """Upload predictions FILE to a hidden-label board (progress bar, retries), or mark a submission final."""
    from hint_eval.board.client import mark_final, submit

    chosen = [x for x in (file, final_id, unfinal_id) if x is not None]
    if len(chosen) != 1:
        raise click.UsageError("give one of: FILE (upload it), --final ID (mark a submission final) or --unfinal ID "
                               "(take the mark off), e.g. 'hint-eval submit preds.parquet --server URL --token T'.")
    if file is None:
        target = final_id if final_id is not None else unfinal_id
        code = mark_final(str(target), server, token, final=final_id is not None, retries=retries, say=click.echo)
    else:
        code = submit(file, server, token, meta=meta, wait=wait, retries=retries, timeout_s=timeout_s,
                      say=click.echo)
    if code:
        sys.exit(code)  # not ctx.exit: hint-eval runs click with standalone_mode=False, which would swallow it


@click.group("board")
def board_group() -> None:
    """Host commands for the hidden-label board."""


@board_group.command("reveal")
@_DB
@reported
def board_reveal(db: str) -> None:
    """End the challenge: private scores and the final (private-half) ranking become public."""
    from hint_eval.board.db import reveal

    when, new = reveal(_factory(db))  # no prompt: hosts script it (it cannot be undone; docs/leaderboard.md)
    if new:
        click.echo(f"revealed at {when:%Y-%m-%d %H:%M:%S} UTC: a running board shows the private ranking within a "
                   "few seconds")
    else:
        click.echo(f"already revealed at {when:%Y-%m-%d %H:%M:%S} UTC; nothing changed")


@board_group.command("add-baselines")
@click.argument("folder", required=False, type=click.Path(file_okay=False, path_type=Path))
@_DB
@click.option("--storage", type=click.Path(file_okay=False, path_type=Path), default=Path("board-storage"),
              show_default=True, help="The board's storage folder (as given to 'hint-eval serve').")
@reported
def board_add_baselines(folder: Path | None, db: str, storage: Path) -> None:
    """Queue the reference submissions in FOLDER (default: submissions/<board's version>) as marked baseline rows."""
    from hint_eval.board.baselines import add_baselines, board_version
    from hint_eval.board.storage import Storage

    factory = _factory(db)
    source = folder if folder is not None else Path("submissions") / board_version(factory)
    added = add_baselines(factory, Storage(storage), source)
    new = [a.model for a in added if a.new]
    known = [a.model for a in added if not a.new]
    if new:
        click.echo(f"queued {len(new)} baseline(s) from {source}: {', '.join(new)}. The running board scores them "
                   "and shows them as rows marked 'baseline', not ranked among the teams.")
    if known:
        click.echo(f"already on the board: {', '.join(known)}")
