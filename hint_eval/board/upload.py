"""Read a ``multipart/form-data`` upload as it streams in, straight to disk, refusing it once it is too large.

The request body is fed to python-multipart's streaming parser in batches of up to
:data:`BATCH` bytes, each in a worker thread (the parser's callbacks write the file, which must
not block the event loop): the ``file`` field goes to a temporary file under ``--storage``
(never into memory), ``meta`` (small) to memory. The byte count is checked on every chunk, so
an oversize upload is refused with 413 as soon as it passes the limit, and a ``Content-Length``
over the limit is refused before a byte of the body is read.

A body that is not a well-formed form is a 400 and leaves nothing behind: a boundary that
RFC 2046 does not allow (more than 70 characters, or other characters), a body that ends
before its closing boundary, a part the parser cannot read, a meta.json nested deeper than
:data:`MAX_META_DEPTH`, or a client that stops sending for :data:`IDLE_S` seconds.
"""

from __future__ import annotations

import re
from collections.abc import AsyncIterator
from dataclasses import dataclass

import anyio
from python_multipart.exceptions import MultipartParseError
from python_multipart.multipart import MultipartParser, parse_options_header
from starlette.concurrency import run_in_threadpool

from hint_eval.board.storage import Storage, UploadFile, UploadTooLarge

MAX_META_BYTES = 1 << 20
MAX_META_DEPTH = 16
_OVERHEAD = 64 << 10  # part headers and boundaries on top of the two fields
FIELDS = ("file", "meta")
BATCH = 1 << 20
IDLE_S = 60.0
# RFC 2046 section 5.1.1: 1 to 70 characters from this set, not ending in a space.
BOUNDARY = re.compile(rb"^[0-9A-Za-z'()+_,\-./:=? ]{0,69}[0-9A-Za-z'()+_,\-./:=?]$")
_STRINGS = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)
_NOT_BRACKETS = re.compile(rb"[^\[\]{}]+")


class UploadRejected(Exception):
    """A request the board refuses; ``status`` is the HTTP status to answer with."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


@dataclass
class Upload:
    """A complete upload: the predictions file (still in ``tmp/``) and the meta.json bytes, if any."""

    file: UploadFile
    meta: bytes | None


def upload_ceiling(limit: int) -> int:
    """The most body bytes an upload of a predictions file of at most ``limit`` bytes may send."""
    return limit + MAX_META_BYTES + _OVERHEAD


def too_large(limit: int) -> tuple[int, str]:
    """The 413 for a body over the limit: (status, message)."""
    return 413, (f"the upload is larger than this board's limit of {limit / 2**20:.3g} MiB (--max-upload-mb). Send a "
                 "smaller file: gzip the CSV (.csv.gz) or write Parquet (hint_eval.write_submission does both).")


def _too_large(limit: int) -> UploadRejected:
    return UploadRejected(*too_large(limit))


def _malformed(what: str) -> UploadRejected:
    return UploadRejected(400, f"the multipart body is malformed: {what}. Nothing was stored. Send the predictions "
                               "file as the form field 'file' (and meta.json as 'meta') with 'hint-eval submit' or "
                               "any HTTP client's multipart upload (curl -F file=@predictions.parquet).")


def json_depth(data: bytes) -> int:
    """How deeply the arrays and objects of the JSON text ``data`` nest (linear; strings are skipped)."""
    brackets = _NOT_BRACKETS.sub(b"", _STRINGS.sub(b"", data))
    depth = deepest = 0
    for byte in brackets:
        depth += 1 if byte in b"[{" else -1
        deepest = max(deepest, depth)
    return deepest


class _Parts:
    """python-multipart callbacks that route each part to its destination."""

    def __init__(self, storage: Storage, limit: int) -> None:
        self.storage = storage
        self.limit = limit
        self.file: UploadFile | None = None
        self.meta: bytearray | None = None
        self.ended = False
        self._target: str | None = None
        self._headers: dict[bytes, bytes] = {}
        self._field = b""
        self._value = b""

    def callbacks(self) -> dict:
        return {
            "on_part_begin": self._begin, "on_header_field": self._header_field,
            "on_header_value": self._header_value, "on_header_end": self._header_end,
            "on_headers_finished": self._headers_finished, "on_part_data": self._data, "on_end": self._end,
        }

    def _begin(self) -> None:
        self._headers, self._target = {}, None

    def _header_field(self, data: bytes, start: int, end: int) -> None:
        self._field += data[start:end]

    def _header_value(self, data: bytes, start: int, end: int) -> None:
        self._value += data[start:end]

    def _header_end(self) -> None:
        self._headers[self._field.strip().lower()] = self._value.strip()
        self._field = self._value = b""

    def _headers_finished(self) -> None:
        _, params = parse_options_header(self._headers.get(b"content-disposition", b""))
        name = params.get(b"name", b"").decode("utf-8", "replace")
        if name not in FIELDS:
            raise UploadRejected(400, f"unexpected form field {name[:64]!r}: expected the field 'file' (the "
                                      "predictions file) and optionally 'meta' (its meta.json). Nothing was stored.")
        if (name == "file" and self.file is not None) or (name == "meta" and self.meta is not None):
            raise UploadRejected(400, f"the form field {name!r} was sent twice: send one predictions file per "
                                      "submission. Nothing was stored.")
        self._target = name
        if name == "file":
            try:
                self.file = self.storage.new_upload(self.limit)  # the client's filename is never used
            except OSError as exc:
                raise _unwritable(exc) from None
        else:
            self.meta = bytearray()

    def _data(self, data: bytes, start: int, end: int) -> None:
        chunk = data[start:end]
        if self._target == "file" and self.file is not None:
            try:
                self.file.write(chunk)
            except UploadTooLarge:
                raise _too_large(self.limit) from None
            except OSError as exc:
                raise _unwritable(exc) from None
        elif self._target == "meta" and self.meta is not None:
            self.meta += chunk
            if len(self.meta) > MAX_META_BYTES:
                raise UploadRejected(413, f"meta.json is larger than {MAX_META_BYTES >> 10} KiB; it should be a "
                                          "few hundred bytes (schemas/submission-meta.schema.json)")

    def _end(self) -> None:
        self.ended = True

    def abort(self) -> None:
        if self.file is not None:
            self.file.abort()


def _unwritable(exc: OSError) -> UploadRejected:
    return UploadRejected(507, f"the board could not store the upload ({exc.strerror or exc}); nothing was kept. "
                               "Tell the host (its disk may be full); try again later.")


def boundary_of(content_type: str) -> bytes:
    """The multipart boundary of ``content_type``; raise UploadRejected (415 or 400) when there is no usable one."""
    kind, params = parse_options_header(content_type)
    boundary = params.get(b"boundary")
    if kind != b"multipart/form-data" or boundary is None:
        raise UploadRejected(415, "expected a multipart/form-data request with the field 'file' (the predictions "
                                  f"file) and optionally 'meta'; got Content-Type {content_type[:200]!r}. "
                                  "'hint-eval submit FILE' sends the right request.")
    if not BOUNDARY.match(boundary):
        raise _malformed(f"its boundary ({len(boundary)} characters) is not one RFC 2046 allows (1 to 70 letters, "
                         "digits or '()+_,-./:=? characters)")
    return boundary


async def read_upload(headers: dict[str, str], body: AsyncIterator[bytes], storage: Storage, limit: int) -> Upload:
    """Stream the multipart ``body`` to ``storage``; raise UploadRejected (with its status) when it is refused."""
    boundary = boundary_of(headers.get("content-type", ""))
    most = upload_ceiling(limit)
    length = headers.get("content-length")
    if length is not None and length.isdigit() and int(length) > most:
        raise _too_large(limit)
    parts = _Parts(storage, limit)
    parser = MultipartParser(boundary, parts.callbacks())
    received = 0
    batch = bytearray()
    chunks = aiter(body)
    try:
        while True:
            try:
                with anyio.fail_after(IDLE_S):
                    chunk = await anext(chunks)
            except StopAsyncIteration:
                break
            except TimeoutError:
                raise _malformed(f"the client sent nothing for {IDLE_S:g} s") from None
            received += len(chunk)
            if received > most:
                raise _too_large(limit)
            batch += chunk
            if len(batch) >= BATCH:
                await run_in_threadpool(parser.write, bytes(batch))
                batch.clear()
        if batch:
            await run_in_threadpool(parser.write, bytes(batch))
        parser.finalize()
        if not parts.ended:
            raise _malformed("it ends before its closing boundary (truncated)")
        if parts.meta is not None and json_depth(bytes(parts.meta)) > MAX_META_DEPTH:
            raise _malformed(f"meta.json nests arrays or objects deeper than {MAX_META_DEPTH} levels; it is a flat "
                             "object of a few fields (schemas/submission-meta.schema.json)")
    except MultipartParseError as exc:
        parts.abort()  # a close and an unlink: quick enough for the event loop, and safe when cancelled
        raise _malformed(f"the parser stopped at byte {getattr(exc, 'offset', '?')} ({exc})") from None
    except BaseException:
        parts.abort()
        raise
    if parts.file is None:
        raise UploadRejected(422, "the form has no field 'file': send the predictions file (.csv, .csv.gz or "
                                  ".parquet) as the field 'file'")
    if parts.file.size == 0:
        parts.abort()
        raise UploadRejected(422, "the field 'file' is empty: expected a predictions file with one row per test "
                                  "frame ('hint-eval describe' shows the format)")
    return Upload(parts.file, None if parts.meta is None else bytes(parts.meta))
