"""Match log: an append-only binary record of every input and output of a match.

Format (little-endian, byte by byte in docs/matchlog.md):

    header  = magic "MIROMLOG" | version u16 | n u16 | tables SHA-256 (32 B)
              | created unix time f64 | engine version (n B UTF-8) | CRC-32 u32
    record  = kind u8 | length u16 | t f64 | payload (length B) | CRC-32 u32

CRC-32 is CRC-32/ISO-HDLC (zlib), over everything before it in the header or
record. Kinds: 1 vision (the UDP datagram as received), 2 referee (one byte,
the command code), 3 output (the radio bytes as written). ``t`` is seconds since
the log was opened, on the host's monotonic clock; replay does not use it.
Every record is flushed to the OS as it is written, so a crash of the match
computer loses at most the record in flight.
"""

from __future__ import annotations

import enum
import hashlib
import os
import queue
import struct
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from firmware_bridge.crc import crc32_iso_hdlc

MAGIC = b"MIROMLOG"
VERSION = 1
MAX_ENGINE_VERSION_BYTES = 1024
MAX_PAYLOAD = 0xFFFF

_HEADER = struct.Struct("<8sHH32sd")
_RECORD = struct.Struct("<BHd")
_CRC = struct.Struct("<I")


class RecordKind(enum.IntEnum):
    VISION = 1
    REFEREE = 2
    OUTPUT = 3


class MatchLogError(ValueError):
    """The file is not a readable match log (bad or truncated header)."""


@dataclass(frozen=True)
class LogHeader:
    version: int
    tables_sha256: bytes
    created_unix: float
    engine_version: str
    size: int  # header bytes, i.e. the offset of the first record


@dataclass(frozen=True)
class LogRecord:
    kind: RecordKind
    t: float
    payload: bytes
    offset: int  # where the record starts in the file


def sha256_file(path: str | os.PathLike[str]) -> bytes:
    """SHA-256 of a tables file, as the header stores it."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 16), b""):
            digest.update(block)
    return digest.digest()


def encode_header(tables_sha256: bytes, engine_version: str, created_unix: float) -> bytes:
    if len(tables_sha256) != 32:
        raise ValueError(f"tables_sha256 must be 32 bytes, got {len(tables_sha256)}")
    version_bytes = engine_version.encode("utf-8")
    if len(version_bytes) > MAX_ENGINE_VERSION_BYTES:
        raise ValueError(f"engine version string longer than {MAX_ENGINE_VERSION_BYTES} bytes")
    body = _HEADER.pack(MAGIC, VERSION, len(version_bytes), tables_sha256, created_unix)
    body += version_bytes
    return body + _CRC.pack(crc32_iso_hdlc(body))


def encode_record(kind: RecordKind, t: float, payload: bytes) -> bytes:
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"record payload of {len(payload)} bytes exceeds {MAX_PAYLOAD}")
    body = _RECORD.pack(RecordKind(kind), len(payload), t) + payload
    return body + _CRC.pack(crc32_iso_hdlc(body))


class MatchLogWriter:
    """Writes a new log (refuses to overwrite one); each append is flushed at once.

    ``fsync=True`` also forces output records to disk (survives power loss, at
    the cost of a disk sync per frame). Write errors (disk full) raise OSError:
    the caller decides whether the match goes on without a log.

    ``background=True`` (what ``mirosot play`` uses) keeps the disk off the caller's
    thread: an append encodes the record (its time taken now, so order and times are
    the caller's) and hands it to a writer thread that writes and flushes (and
    fsyncs). A write error there is raised, as OSError, by the next append; a disk
    that stalls for longer than ``max_pending`` records (a minute at 60 Hz by
    default) is reported the same way. ``close`` waits for every record handed over.
    """

    MAX_PENDING = 3 * 3600  # vision + output (+ referee) records: about a minute

    def __init__(
        self,
        path: str | os.PathLike[str],
        tables_sha256: bytes,
        engine_version: str,
        *,
        fsync: bool = False,
        clock: Callable[[], float] = time.monotonic,
        background: bool = False,
        max_pending: int = MAX_PENDING,
    ) -> None:
        header = encode_header(tables_sha256, engine_version, time.time())
        self.path = Path(path)
        self._file: BinaryIO | None = open(self.path, "xb")  # closed in close()
        self._fsync = fsync
        self._clock = clock
        self._t0 = clock()
        self.records_written = 0
        self._max_pending = max_pending
        self._queue: queue.SimpleQueue[tuple[bytes, bool] | None] | None = None
        self._thread: threading.Thread | None = None
        self.error: OSError | None = None  # the writer thread's failure, if any
        self._write(header, sync=True)
        if background:
            self._queue = queue.SimpleQueue()
            self._thread = threading.Thread(target=self._drain, name="match-log", daemon=True)
            self._thread.start()

    def _drain(self) -> None:
        assert self._queue is not None
        while (item := self._queue.get()) is not None:
            if self.error is not None:
                continue  # the log is broken: take the rest, write nothing
            try:
                self._write_now(*item)
            except OSError as err:
                self.error = err

    def _write(self, data: bytes, sync: bool = False) -> None:
        if self._file is None:
            raise ValueError(f"match log {self.path} is closed")
        if self._queue is None:
            self._write_now(data, sync)
            return
        if self.error is not None:
            raise OSError(f"match log {self.path}: {self.error}")
        if self._queue.qsize() >= self._max_pending:
            self.error = OSError(f"the disk took none of the last {self._max_pending} records")
            raise OSError(f"match log {self.path}: {self.error}")
        self._queue.put((data, sync))

    def _write_now(self, data: bytes, sync: bool) -> None:
        assert self._file is not None
        self._file.write(data)
        self._file.flush()
        if sync and self._fsync:
            os.fsync(self._file.fileno())

    def _append(self, kind: RecordKind, payload: bytes, sync: bool = False) -> None:
        self._write(encode_record(kind, self._clock() - self._t0, bytes(payload)), sync)
        self.records_written += 1

    def append_vision(self, datagram: bytes) -> None:
        """The vision datagram exactly as received (before any check or mirroring)."""
        self._append(RecordKind.VISION, datagram)

    def append_referee(self, command: int) -> None:
        """A referee command code (0..255; see firmware_bridge.referee)."""
        if not 0 <= int(command) <= 255:
            raise ValueError(f"referee command code {command} does not fit a byte")
        self._append(RecordKind.REFEREE, bytes([int(command)]))

    def append_output(self, radio_bytes: bytes) -> None:
        """The radio bytes exactly as written; ends the frame (fsync here if asked)."""
        self._append(RecordKind.OUTPUT, radio_bytes, sync=True)

    def close(self) -> None:
        if self._queue is not None and self._thread is not None:
            self._queue.put(None)
            self._thread.join()  # every record handed over is on disk (or self.error says)
            self._queue, self._thread = None, None
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> MatchLogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class LogRead:
    """What ``read_log`` found; unpacks as ``header, records, stopped_at``.

    ``stopped_at`` is None when the file ends exactly after its last record,
    else the byte offset where the truncated or corrupt tail begins, and
    ``tail_reason`` says what was wrong there.
    """

    def __init__(
        self,
        header: LogHeader,
        records: list[LogRecord],
        stopped_at: int | None,
        tail_reason: str,
    ) -> None:
        self.header = header
        self.records = records
        self.stopped_at = stopped_at
        self.tail_reason = tail_reason

    def __iter__(self) -> Iterator[object]:
        return iter((self.header, self.records, self.stopped_at))


def parse_header(data: bytes) -> LogHeader:
    if len(data) < _HEADER.size + _CRC.size:
        raise MatchLogError(f"file of {len(data)} bytes is too short for a match log header")
    magic, version, n, tables_sha256, created = _HEADER.unpack_from(data)
    if magic != MAGIC:
        raise MatchLogError(f"not a match log (magic {magic!r})")
    if version != VERSION:
        raise MatchLogError(f"match log format version {version}; this reader knows {VERSION}")
    end = _HEADER.size + n
    if n > MAX_ENGINE_VERSION_BYTES or len(data) < end + _CRC.size:
        raise MatchLogError("match log header is truncated")
    (crc,) = _CRC.unpack_from(data, end)
    if crc32_iso_hdlc(data[:end]) != crc:
        raise MatchLogError("match log header CRC-32 mismatch")
    try:
        engine_version = data[_HEADER.size : end].decode("utf-8")
    except UnicodeDecodeError as err:
        raise MatchLogError("engine version string is not UTF-8") from err
    return LogHeader(version, tables_sha256, created, engine_version, end + _CRC.size)


def read_log(path: str | os.PathLike[str]) -> LogRead:
    """Every whole, intact record, and where (and why) reading stopped if it stopped early.

    MatchLogError if the header itself is unreadable. A record is trusted only
    if its kind is known and its CRC matches; the first one that fails ends the
    read, since its length field cannot be trusted to find the next.
    """
    data = Path(path).read_bytes()
    header = parse_header(data)
    records: list[LogRecord] = []
    offset = header.size
    while offset < len(data):
        if len(data) - offset < _RECORD.size + _CRC.size:
            return LogRead(header, records, offset, "truncated record header")
        kind, length, t = _RECORD.unpack_from(data, offset)
        end = offset + _RECORD.size + length
        if kind not in RecordKind._value2member_map_:
            return LogRead(header, records, offset, f"unknown record kind {kind}")
        if len(data) < end + _CRC.size:
            return LogRead(header, records, offset, "truncated record")
        (crc,) = _CRC.unpack_from(data, end)
        if crc32_iso_hdlc(data[offset:end]) != crc:
            return LogRead(header, records, offset, "record CRC-32 mismatch")
        payload = data[offset + _RECORD.size : end]
        records.append(LogRecord(RecordKind(kind), t, payload, offset))
        offset = end + _CRC.size
    return LogRead(header, records, None, "")
