"""Team tokens and team administration.

A token is ``hb_<key id>_<secret>``: the key id finds the team's row, and the SHA-256 of the
whole token is compared with the stored hash by :func:`hmac.compare_digest` (constant time).
Tokens carry 256 random bits, so a plain SHA-256 is enough (a slow password hash protects
guessable secrets, which these are not). The token is printed once and never stored.
"""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, sessionmaker

from hint_eval.board.db import BASELINE_KEY, Submission, Team, now, transaction
from hint_eval.board.errors import BoardError
from schemas.kit.params import Matches, Param

TOKEN_PATTERN = re.compile(r"^hb_([0-9a-f]{16})_([A-Za-z0-9_-]{43})$")
TEAM_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9 ._-]{0,63}$")
TEAM = Param("name", Matches(TEAM_NAME.pattern, "a team name of 1-64 characters: letters, digits, space, '.', '_' "
                                                "or '-', starting with a letter or a digit"),
             caller="add_team", fix="For example 'vision-lab'.")


def hash_token(token: str) -> str:
    """The stored form of ``token``."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def new_token() -> tuple[str, str]:
    """A fresh ``(key_id, token)``."""
    key_id = secrets.token_hex(8)
    return key_id, f"hb_{key_id}_{secrets.token_urlsafe(32)}"


def team_for_token(session: Session, token: str) -> Team | None:
    """The active team whose token is ``token``, or None (unknown, malformed or revoked)."""
    match = TOKEN_PATTERN.match(token or "")
    if match is None:
        return None
    team = session.scalar(select(Team).where(Team.key_id == match.group(1)))
    if team is None or team.revoked_at is not None:
        return None
    return team if hmac.compare_digest(team.token_hash, hash_token(token)) else None


def add_team(factory: sessionmaker[Session], name: str) -> str:
    """Create team ``name`` and return its token (shown once)."""
    TEAM.check(name, BoardError)
    key_id, token = new_token()
    try:
        with transaction(factory) as session:
            session.add(Team(name=name, key_id=key_id, token_hash=hash_token(token)))
    except IntegrityError:
        raise BoardError(f"team {name!r} already exists. Choose another name, or 'hint-eval team revoke {name}' "
                         "and add it under a new name to issue a new token.") from None
    return token


def revoke_team(factory: sessionmaker[Session], name: str) -> None:
    """Revoke team ``name``'s token: its requests get 401 from now on; its submissions stay on the board."""
    with transaction(factory) as session:
        team = session.scalar(select(Team).where(Team.name == name))
        if team is None:
            known = ", ".join(session.scalars(select(Team.name).where(Team.key_id != BASELINE_KEY)
                                              .order_by(Team.name))) or "none yet"
            raise BoardError(f"no team named {name!r} (teams: {known}). 'hint-eval team list' shows them.")
        if team.revoked_at is None:
            team.revoked_at = now()


@dataclass(frozen=True)
class TeamInfo:
    """A row of ``hint-eval team list``."""

    name: str
    created_at: datetime
    revoked_at: datetime | None
    submissions: int


def list_teams(factory: sessionmaker[Session]) -> list[TeamInfo]:
    """Every team with its number of submissions, by name."""
    with factory() as session:
        counts = dict(session.execute(select(Submission.team_id, func.count()).group_by(Submission.team_id)).all())
        return [TeamInfo(t.name, t.created_at, t.revoked_at, int(counts.get(t.id, 0)))
                for t in session.scalars(select(Team).where(Team.key_id != BASELINE_KEY).order_by(Team.name))]
