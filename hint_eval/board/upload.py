"""Read a ``multipart/form-data`` upload as it streams in, straight to disk, refusing it once it is too large.

The request body is fed chunk by chunk to python-multipart's streaming parser: the ``file``
field goes to a temporary file under ``--storage`` (never into memory), ``meta`` (small) to
memory. The byte count is checked on every chunk, so an oversize upload is refused with 413
as soon as it passes the limit, and a ``Content-Length`` over the limit is refused before a
byte of the body is read.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from dataclasses import dataclass

from python_multipart.exceptions import MultipartParseError
from python_multipart.multipart import MultipartParser, parse_options_header

from hint_eval.board.storage import Storage, UploadFile, UploadTooLarge

MAX_META_BYTES = 1 << 20
_OVERHEAD = 64 << 10  # part headers and boundaries on top of the two fields
FIELDS = ("file", "meta")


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


def _too_large(limit: int) -> UploadRejected:
    return UploadRejected(413, f"the upload is larger than this board's limit of {limit / 2**20:.3g} MiB "
                               "(--max-upload-mb). Send a smaller file: gzip the CSV (.csv.gz) or write Parquet "
                               "(hint_eval.write_submission does both).")


class _Parts:
    """python-multipart callbacks that route each part to its destination."""

    def __init__(self, storage: Storage, limit: int) -> None:
        self.storage = storage
        self.limit = limit
        self.file: UploadFile | None = None
        self.meta: bytearray | None = None
        self._target: str | None = None
        self._headers: dict[bytes, bytes] = {}
        self._field = b""
        self._value = b""

    def callbacks(self) -> dict:
        return {
            "on_part_begin": self._begin, "on_header_field": self._header_field,
            "on_header_value": self._header_value, "on_header_end": self._header_end,
            "on_headers_finished": self._headers_finished, "on_part_data": self._data,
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
            raise UploadRejected(400, f"unexpected form field {name!r}: expected the field 'file' (the predictions "
                                      "file) and optionally 'meta' (its meta.json)")
        if (name == "file" and self.file is not None) or (name == "meta" and self.meta is not None):
            raise UploadRejected(400, f"the form field {name!r} was sent twice: send one predictions file per "
                                      "submission")
        self._target = name
        if name == "file":
            self.file = self.storage.new_upload(self.limit)  # the client's filename is never used
        else:
            self.meta = bytearray()

    def _data(self, data: bytes, start: int, end: int) -> None:
        chunk = data[start:end]
        if self._target == "file" and self.file is not None:
            try:
                self.file.write(chunk)
            except UploadTooLarge:
                raise _too_large(self.limit) from None
        elif self._target == "meta" and self.meta is not None:
            self.meta += chunk
            if len(self.meta) > MAX_META_BYTES:
                raise UploadRejected(413, f"meta.json is larger than {MAX_META_BYTES >> 10} KiB; it should be a "
                                          "few hundred bytes (schemas/submission-meta.schema.json)")

    def abort(self) -> None:
        if self.file is not None:
            self.file.abort()


async def read_upload(headers: dict[str, str], body: AsyncIterator[bytes], storage: Storage, limit: int) -> Upload:
    """Stream the multipart ``body`` to ``storage``; raise UploadRejected (with its status) when it is refused."""
    kind, params = parse_options_header(headers.get("content-type", ""))
    boundary = params.get(b"boundary")
    if kind != b"multipart/form-data" or not boundary:
        raise UploadRejected(415, "expected a multipart/form-data request with the field 'file' (the predictions "
                                  f"file) and optionally 'meta'; got Content-Type {headers.get('content-type')!r}. "
                                  "'hint-eval submit FILE' sends the right request.")
    most = limit + MAX_META_BYTES + _OVERHEAD
    length = headers.get("content-length")
    if length is not None and length.isdigit() and int(length) > most:
        raise _too_large(limit)
    parts = _Parts(storage, limit)
    parser = MultipartParser(boundary, parts.callbacks())
    received = 0
    try:
        async for chunk in body:
            received += len(chunk)
            if received > most:
                raise _too_large(limit)
            parser.write(chunk)
        parser.finalize()
    except MultipartParseError as exc:
        parts.abort()
        raise UploadRejected(400, f"the multipart body could not be parsed ({exc}); send it with "
                                  "'hint-eval submit' or any HTTP client's multipart upload") from None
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
