"""Match log: round trip, flushing, and readers that survive truncation and corruption."""

from __future__ import annotations

import hashlib
import struct
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from firmware_bridge import matchlog as ml
from firmware_bridge import radio
from firmware_bridge.referee import RefereeCommand

SHA = hashlib.sha256(b"tables").digest()


def write_sample(path: Path, frames: int = 3) -> list[tuple[ml.RecordKind, bytes]]:
    """A small match: a referee call, then per frame a vision datagram and an output packet."""
    now = [10.0]
    written: list[tuple[ml.RecordKind, bytes]] = []
    with ml.MatchLogWriter(path, SHA, "engine 0.1.0 (abc123)", clock=lambda: now[0]) as log:
        log.append_referee(RefereeCommand.KICKOFF_US)
        written.append((ml.RecordKind.REFEREE, bytes([2])))
        for f in range(frames):
            now[0] += 1 / 60
            vision = bytes([f]) * 148
            out = radio.encode(np.full((5, 2), f * 10), f)
            log.append_vision(vision)
            log.append_output(out)
            written += [(ml.RecordKind.VISION, vision), (ml.RecordKind.OUTPUT, out)]
    return written


def test_round_trip(tmp_path: Path) -> None:
    path = tmp_path / "m.mlog"
    written = write_sample(path)
    header, records, stopped_at = ml.read_log(path)
    assert stopped_at is None
    assert header.version == 1 and header.tables_sha256 == SHA
    assert header.engine_version == "engine 0.1.0 (abc123)"
    assert [(r.kind, r.payload) for r in records] == written
    ts = [r.t for r in records]
    assert ts == sorted(ts) and ts[0] == 0.0 and ts[-1] == pytest.approx(3 / 60)
    assert RefereeCommand(records[0].payload[0]) is RefereeCommand.KICKOFF_US


def test_header_layout(tmp_path: Path) -> None:
    path = tmp_path / "m.mlog"
    write_sample(path, frames=0)
    data = path.read_bytes()
    assert data[:8] == b"MIROMLOG"
    assert struct.unpack_from("<HH", data, 8) == (1, len("engine 0.1.0 (abc123)"))
    assert data[12:44] == SHA
    assert data[52 : 52 + 21] == b"engine 0.1.0 (abc123)"


def test_every_record_is_flushed_as_written(tmp_path: Path) -> None:
    # Tried: reading the log while the writer is still open (as after a crash).
    path = tmp_path / "m.mlog"
    log = ml.MatchLogWriter(path, SHA, "v")
    log.append_vision(b"\x01" * 148)
    log.append_output(b"\x00\x02\x00")
    _, records, stopped_at = ml.read_log(path)
    assert len(records) == 2 and stopped_at is None
    log.close()
    with pytest.raises(ValueError, match="closed"):
        log.append_vision(b"")


def test_refuses_to_overwrite(tmp_path: Path) -> None:
    path = tmp_path / "m.mlog"
    write_sample(path, frames=1)
    with pytest.raises(FileExistsError):
        ml.MatchLogWriter(path, SHA, "v")


@pytest.mark.parametrize(
    "sha, version, message",
    [(b"short", "v", "32 bytes"), (SHA, "x" * 2000, "longer")],
)
def test_writer_refuses_bad_header_fields(tmp_path: Path, sha: bytes, version: str,
                                          message: str) -> None:  # fmt: skip
    with pytest.raises(ValueError, match=message):
        ml.MatchLogWriter(tmp_path / "m.mlog", sha, version)
    assert not (tmp_path / "m.mlog").exists()


def test_writer_refuses_bad_records(tmp_path: Path) -> None:
    with ml.MatchLogWriter(tmp_path / "m.mlog", SHA, "v") as log:
        with pytest.raises(ValueError, match="exceeds"):
            log.append_vision(b"\x00" * 70000)
        with pytest.raises(ValueError, match="byte"):
            log.append_referee(300)
    assert ml.read_log(tmp_path / "m.mlog").records == []


def test_truncated_at_every_byte(tmp_path: Path) -> None:
    # Tried: the file cut at every byte after the header (a crash mid-write): every whole
    # record is kept and stopped_at is the start of the first incomplete one.
    path = tmp_path / "m.mlog"
    write_sample(path)
    data = path.read_bytes()
    header, records, _ = ml.read_log(path)
    ends = [r.offset for r in records[1:]] + [len(data)]
    cut_path = tmp_path / "cut.mlog"
    for cut in range(header.size, len(data) + 1):
        cut_path.write_bytes(data[:cut])
        result = ml.read_log(cut_path)
        whole = [r for r, end in zip(records, ends, strict=True) if end <= cut]
        assert result.records == whole, cut
        if cut in (header.size, *ends):
            assert result.stopped_at is None, cut
        else:
            assert result.stopped_at == records[len(whole)].offset, cut
            assert "truncated" in result.tail_reason


def test_truncated_header_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "m.mlog"
    ml.MatchLogWriter(path, SHA, "engine").close()
    data = path.read_bytes()
    assert ml.read_log(path).header.size == len(data)
    for cut in range(len(data)):
        path.write_bytes(data[:cut])
        with pytest.raises(ml.MatchLogError):
            ml.read_log(path)


@pytest.mark.parametrize(
    "offset, value, message",
    [(0, b"X", "magic"), (8, b"\x02", "version"), (20, b"\xff", "CRC"), (10, b"\xff", "truncated")],
)
def test_corrupt_header(tmp_path: Path, offset: int, value: bytes, message: str) -> None:
    path = tmp_path / "m.mlog"
    write_sample(path, frames=1)
    data = bytearray(path.read_bytes())
    data[offset : offset + 1] = value
    path.write_bytes(bytes(data))
    with pytest.raises(ml.MatchLogError, match=message):
        ml.read_log(path)


@settings(max_examples=100)
@given(st.data())
def test_corrupt_record_stops_there(tmp_path_factory: pytest.TempPathFactory,
                                    data: st.DataObject) -> None:  # fmt: skip
    # Tried: one byte of a record changed (any record, any field): the records before it
    # are kept intact and the reader stops at the start of the damaged one.
    path = tmp_path_factory.mktemp("log") / "m.mlog"
    write_sample(path)
    raw = bytearray(path.read_bytes())
    header, records, _ = ml.read_log(path)
    pos = data.draw(st.integers(header.size, len(raw) - 1))
    raw[pos] ^= data.draw(st.integers(1, 255))
    path.write_bytes(bytes(raw))
    result = ml.read_log(path)
    damaged = max(i for i, r in enumerate(records) if r.offset <= pos)
    assert result.records == records[:damaged]
    assert result.stopped_at == records[damaged].offset
    assert result.tail_reason


def test_sha256_file(tmp_path: Path) -> None:
    path = tmp_path / "team.bin"
    path.write_bytes(b"tables" * 50000)
    assert ml.sha256_file(path) == hashlib.sha256(b"tables" * 50000).digest()
