"""Stream a URL (http, https, file) to disk with a progress bar, resume, and a sha256 check.

Uses the standard library's ``urllib.request`` (certificate-checked HTTPS, proxies from the
environment); there is no hand-written HTTP. A download goes to ``<dest>.part`` beside a small
``<dest>.part.json`` that records the URL and expected digest. When the server advertises
``Accept-Ranges: bytes``, an interrupted transfer continues from where it stopped (in the same
call, up to ``retries`` times, and in a later call for the same URL and digest); otherwise it
restarts from zero and the partial file is deleted on failure. The finished file is hashed
and renamed to ``dest`` only when its sha256 matches; a mismatch deletes it and says so.
"""

from __future__ import annotations

import http.client
import json
import re
import socket
import ssl
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Callable
from pathlib import Path

from hint_data.errors import ChecksumError, DownloadError
from schemas.kit.sha256 import sha256_file

SCHEMES = ("http", "https", "file")
_HEX64 = re.compile(r"^[0-9a-fA-F]{64}$")
_CHUNK = 1 << 16
USER_AGENT = "hint-bench-data/0.1 (+urllib)"


def check_url(url: str) -> str:
    """Return ``url`` when its scheme is http, https or file, else raise :class:`DownloadError`."""
    scheme = urllib.parse.urlsplit(url).scheme.lower()
    if scheme not in SCHEMES:
        raise DownloadError(
            f"cannot download {url!r}: expected an http, https or file URL, got scheme {scheme or '(none)'!r}. "
            f"For a local archive use file:///absolute/path/hint-<version>.tar.gz."
        )
    return url


def check_sha256(value: str, where: str) -> str:
    """Return ``value`` lower-cased when it is 64 hex digits, else raise :class:`ChecksumError`."""
    if not isinstance(value, str) or not _HEX64.match(value.strip()):
        raise ChecksumError(f"{where}: expected a sha256 of 64 hex digits, got {value!r}.")
    return value.strip().lower()


def _open(url: str, offset: int, timeout: float):
    headers = {"User-Agent": USER_AGENT}
    if offset:
        headers["Range"] = f"bytes={offset}-"
    return urllib.request.urlopen(urllib.request.Request(url, headers=headers), timeout=timeout)


def _describe(exc: BaseException) -> str:
    if isinstance(exc, urllib.error.HTTPError):
        return f"HTTP {exc.code} {exc.reason}"
    if isinstance(exc, urllib.error.URLError):
        if isinstance(exc.reason, ssl.SSLCertVerificationError):
            return (f"{exc.reason} (the server's certificate is not trusted; for a private certificate authority "
                    f"point SSL_CERT_FILE at its certificate)")
        return f"{exc.reason}"
    return f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__


def fetch_text(url: str, *, timeout: float = 30.0, limit: int = 1 << 16) -> str:
    """Read a small text resource (a ``.sha256`` file) into memory."""
    check_url(url)
    try:
        with _open(url, 0, timeout) as response:
            return response.read(limit).decode("utf-8", errors="replace")
    except (urllib.error.URLError, OSError, http.client.HTTPException, ValueError) as exc:
        raise DownloadError(f"could not read {url}: {_describe(exc)}.") from None


def published_sha256(url: str, *, timeout: float = 30.0) -> str:
    """The digest in the ``.sha256`` file beside ``url`` (``sha256sum`` format: ``<hex>  <name>``)."""
    side = url + ".sha256"
    try:
        text = fetch_text(side, timeout=timeout)
    except DownloadError as exc:
        raise ChecksumError(
            f"no sha256 for {url}: {exc} Without a digest the archive is not extracted. Pass --sha256 HEX "
            f"(sha256=...) with the digest published by whoever hosts it."
        ) from None
    first = text.strip().split()[0] if text.strip() else ""
    return check_sha256(first, f"{side} (first field)")


class _Progress:
    """A tqdm bar on stderr, or nothing."""

    def __init__(self, enabled: bool, total: int | None, initial: int, name: str):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=initial, unit="B", unit_scale=True, unit_divisor=1024,
                            desc=name, file=sys.stderr, leave=False, disable=None)

    def update(self, n: int) -> None:
        if self.bar is not None:
            self.bar.update(n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _sidecar_matches(side: Path, url: str, sha256: str) -> bool:
    try:
        state = json.loads(side.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return False
    return state.get("url") == url and state.get("sha256") == sha256 and bool(state.get("ranges"))


def _transfer(url: str, part: Path, offset: int, timeout: float, progress: bool, state: dict,
              on_headers: Callable[[], None]) -> None:
    """One attempt: append to ``part`` from ``offset`` (or rewrite it when the server ignores the range).

    Sets ``state["ranges"]`` and calls ``on_headers`` as soon as the response headers say whether
    the server supports ranges (so that even an interrupted transfer can be resumed later).
    """
    with _open(url, offset, timeout) as response:
        status = getattr(response, "status", None) or 200
        state["ranges"] = response.headers.get("Accept-Ranges", "").lower() == "bytes" or status == 206
        on_headers()
        resumed = offset > 0 and status == 206 and (response.headers.get("Content-Range") or "").startswith(
            f"bytes {offset}-"
        )
        if not resumed:
            offset = 0  # the server sent the whole file: start again
        length = response.headers.get("Content-Length")
        total = offset + int(length) if length and length.isdigit() else None
        bar = _Progress(progress, total, offset, part.name.removesuffix(".part"))
        written = offset
        try:
            with open(part, "ab" if resumed else "wb") as out:
                while chunk := response.read(_CHUNK):
                    out.write(chunk)
                    written += len(chunk)
                    bar.update(len(chunk))
        finally:
            bar.close()
        if total is not None and written < total:
            raise http.client.IncompleteRead(b"", total - written)


def download(
    url: str, dest: Path, sha256: str, *, progress: bool = True, retries: int = 3, timeout: float = 30.0,
    backoff: float = 0.5, digest_source: str = "expected",
) -> Path:
    """Download ``url`` to ``dest`` and check it against ``sha256``; return ``dest``.

    ``digest_source`` names where the digest came from, for the mismatch message. Raises
    :class:`DownloadError` when the URL cannot be fetched (after ``retries`` attempts for
    interrupted transfers) and :class:`ChecksumError` when the bytes do not match (the file is
    deleted).
    """
    check_url(url)
    sha256 = check_sha256(sha256, f"digest for {url}")
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    part = dest.with_name(dest.name + ".part")
    side = dest.with_name(dest.name + ".part.json")
    state = {"ranges": _sidecar_matches(side, url, sha256)}
    if not state["ranges"]:
        part.unlink(missing_ok=True)
    last: BaseException | None = None
    attempts = 0

    def record() -> None:
        side.write_text(json.dumps({"url": url, "sha256": sha256, "ranges": state["ranges"]}), encoding="utf-8")

    for attempt in range(max(1, retries)):
        attempts = attempt + 1
        offset = part.stat().st_size if part.exists() and state["ranges"] else 0
        try:
            _transfer(url, part, offset, timeout, progress, state, record)
            last = None
            break
        except urllib.error.HTTPError as exc:
            last = exc
            if exc.code == 416:  # our partial file is stale: restart from zero
                part.unlink(missing_ok=True)
                state["ranges"] = False
            elif exc.code < 500:
                break
        except urllib.error.URLError as exc:
            last = exc
            if not isinstance(exc.reason, TimeoutError | socket.timeout):
                break  # refused, unknown host, missing file: retrying will not help
        except (http.client.HTTPException, OSError) as exc:  # cut connection, reset, timeout mid-stream
            last = exc
        if part.exists():
            record()
        if attempt + 1 < retries:
            time.sleep(backoff * (attempt + 1))
    if last is not None:
        kept = part.exists() and part.stat().st_size > 0 and bool(state["ranges"])
        note = (
            f" The {part.stat().st_size} bytes received are kept in {part}; the next attempt resumes from there."
            if kept else " Nothing was kept."
        )
        if not kept:
            part.unlink(missing_ok=True)
            side.unlink(missing_ok=True)
        raise DownloadError(
            f"could not download {url}: {_describe(last)} (after {attempts} attempt(s)).{note} Check the URL and "
            f"your connection, try another mirror with --url, or regenerate with --source regenerate."
        )
    found = sha256_file(part)
    if found != sha256:
        part.unlink(missing_ok=True)
        side.unlink(missing_ok=True)
        raise ChecksumError(
            f"the file downloaded from {url} has sha256 {found}, but the {digest_source} digest is {sha256}. "
            f"It was deleted and nothing was extracted. The mirror may be corrupt or hold another version: "
            f"try another mirror (--url) or regenerate with --source regenerate."
        )
    part.replace(dest)
    side.unlink(missing_ok=True)
    return dest
