"""Who may start an upload now: one upload in flight per team, within the storage quota and the free disk.

An upload is admitted before a byte of its body is read, and holds a reservation of the bytes
it may still write (its ``Content-Length``, or the upload limit when it sends none) until its
row is in the database or it is refused. The quota counts the stored predictions files (the
database's ``size_bytes``) plus every reservation, so parallel uploads cannot together pass
it. Admissions are taken one at a time; the reservations are read before the stored bytes, so
an upload finishing meanwhile is counted twice rather than not at all.

The gate is per server process: two servers on one database each keep their own.
"""

from __future__ import annotations

import asyncio
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from sqlalchemy.orm import Session, sessionmaker
from starlette.concurrency import run_in_threadpool

from hint_eval.board.queries import stored_bytes

FREE_MARGIN = 256 << 20  # the disk keeps this much free besides the reservations (the database, the results)
BUSY_RETRY_S = 5


@dataclass(frozen=True)
class Refusal:
    """Why an upload may not start: HTTP status, message, extra headers."""

    status: int
    message: str
    headers: dict[str, str] = field(default_factory=dict)


@dataclass
class UploadGate:
    """Uploads in flight (team id -> reserved bytes) under a storage quota."""

    quota_bytes: int
    root: Path
    _flight: dict[int, int] = field(default_factory=dict)
    _lock: asyncio.Lock = field(default_factory=asyncio.Lock)

    async def admit(self, factory: sessionmaker[Session], team_id: int, team_name: str, reserve: int) -> Refusal | None:
        """Admit team ``team_id``'s upload of at most ``reserve`` bytes, or say why not (then nothing is held)."""
        async with self._lock:
            if team_id in self._flight:
                return Refusal(429, f"team {team_name!r} already has an upload in progress; this board takes one "
                                    "upload per team at a time. Wait until it is answered, then send the next.",
                               {"Retry-After": str(BUSY_RETRY_S)})
            reserved = sum(self._flight.values())
            stored = await run_in_threadpool(stored_bytes, factory)
            if stored + reserved + reserve > self.quota_bytes:
                return Refusal(507, f"the board's storage is full: {stored / 2**20:,.0f} MiB stored and "
                                    f"{reserved / 2**20:,.0f} MiB being uploaded, of a quota of "
                                    f"{self.quota_bytes / 2**20:,.0f} MiB (--storage-quota-mb), leave no room for "
                                    f"this upload of up to {reserve / 2**20:,.1f} MiB. Nothing was stored; tell the "
                                    "host, who can raise the quota.")
            free = await run_in_threadpool(lambda: shutil.disk_usage(self.root).free)
            if free - reserved - reserve < FREE_MARGIN:
                return Refusal(507, f"the board's disk is nearly full ({free / 2**20:,.0f} MiB free); nothing was "
                                    "stored. Tell the host; try again later.")
            self._flight[team_id] = reserve
            return None

    def release(self, team_id: int) -> None:
        """The team's upload is stored or refused: its reservation ends."""
        self._flight.pop(team_id, None)

    def in_flight(self) -> int:
        """Uploads being received now."""
        return len(self._flight)
