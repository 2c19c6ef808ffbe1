"""Re-run a match log: prove the output bytes identical (``--verify``; ``--out`` draws it,
firmware_bridge/draw_log.py).

Verification follows the rule of ``firmware_bridge.frameloop``: state starts at
side ``left``, game state ``stop``, sequence number 0; referee records change
the state; every vision record is stepped through a fresh engine (with the
tables whose SHA-256 the header names) at the next output record. Each output
record must then be byte for byte either the engine's packet for that frame or
the STOP_ALL packet with that sequence number (a fail-safe stop, which the
packet's own flags byte records). Anything else is a difference, and the first
is reported with both packets decoded.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from firmware_bridge import radio
from firmware_bridge.cobs import CobsDecodeError, cobs_decode
from firmware_bridge.frameloop import MatchState, engine_packet, engine_version
from firmware_bridge.matchlog import LogRead, RecordKind, read_log
from firmware_bridge.referee import RefereeCommand
from firmware_bridge.vision_udp import VisionPacket, VisionPacketError, unpack_vision


class TablesMismatch(ValueError):
    """The tables given are not the ones the log was played with."""


@dataclass
class Difference:
    """The first output that did not match."""

    output_index: int  # 0-based among output records
    seq: int
    record_offset: int
    vision_frame: int | None  # the frame it answered, None for a watchdog stop
    expected: bytes  # the engine packet (or the stop packet when no frame was pending)
    actual: bytes

    def describe(self) -> str:
        frame = "no vision frame (watchdog stop expected)" if self.vision_frame is None \
            else f"vision frame {self.vision_frame}"
        return (f"first difference at output #{self.output_index} (seq {self.seq}, record at "
                f"byte {self.record_offset}, {frame}):\n"
                f"  expected {self.expected.hex(' ')}\n    = {_decoded(self.expected)}\n"
                f"  logged   {self.actual.hex(' ')}\n    = {_decoded(self.actual)}")


@dataclass
class VerifyReport:
    outputs: int = 0
    engine_outputs: int = 0  # outputs equal to the engine's packet
    stop_outputs: int = 0  # fail-safe STOP_ALL packets
    vision_frames: int = 0
    referee_calls: int = 0
    mismatches: int = 0
    first: Difference | None = None
    problems: list[str] = field(default_factory=list)  # records that make no sense
    stopped_at: int | None = None
    tail_reason: str = ""
    engine_version_logged: str = ""
    engine_version_now: str = ""

    @property
    def identical(self) -> bool:
        return self.mismatches == 0 and not self.problems

    def summary(self) -> str:
        lines = [f"{self.outputs} output packets checked: {self.engine_outputs} engine, "
                 f"{self.stop_outputs} fail-safe stop; {self.vision_frames} vision frames, "
                 f"{self.referee_calls} referee calls"]
        if self.engine_version_logged != self.engine_version_now:
            lines.append(f"note: log written by {self.engine_version_logged!r}, "
                         f"replayed with {self.engine_version_now!r}")
        if self.stopped_at is not None:
            lines.append(f"log ends early: {self.tail_reason} at byte {self.stopped_at}; "
                         f"every whole record before it was replayed")
        lines += [f"problem: {p}" for p in self.problems[:10]]
        if self.first is not None:
            lines.append(self.first.describe())
            lines.append(f"{self.mismatches} output packets differ")
        lines.append("IDENTICAL" if self.identical else "DIFFERENT")
        return "\n".join(lines)


def _decoded(wire: bytes) -> str:
    try:
        if len(wire) != radio.WIRE_LEN or wire[0] or wire[-1]:
            raise radio.RadioPacketError("not one framed packet")
        packet = radio.parse_raw(cobs_decode(wire[1:-1]))
    except (CobsDecodeError, radio.RadioPacketError) as err:
        return f"undecodable ({err})"
    return f"seq {packet.seq} flags {packet.flags:#04x} wheels {packet.wheels.tolist()}"


def table_bytes(tables: str | os.PathLike[str] | None) -> bytes:
    """The bytes of ``tables`` (a path), or of the packaged default for None / 'default'."""
    if tables is None or str(tables) == "default":
        from engine_c import default_tables

        return default_tables()
    return Path(tables).read_bytes()


def check_tables(log: LogRead, tables: bytes) -> None:
    digest = hashlib.sha256(tables).digest()
    if digest != log.header.tables_sha256:
        raise TablesMismatch(
            f"the log was played with tables of SHA-256 {log.header.tables_sha256.hex()}, "
            f"the tables given have {digest.hex()}; pass the right file with --tables")


def verify(path: str | os.PathLike[str], tables: bytes) -> VerifyReport:
    """Re-run the log at ``path`` with ``tables``; TablesMismatch if the hash differs."""
    from engine_c import Engine

    log = read_log(path)
    check_tables(log, tables)
    engine = Engine(tables)
    report = VerifyReport(stopped_at=log.stopped_at, tail_reason=log.tail_reason,
                          engine_version_logged=log.header.engine_version,
                          engine_version_now=engine_version())
    state = MatchState()
    pending: VisionPacket | None = None
    for record in log.records:
        if record.kind is RecordKind.VISION:
            if pending is not None:
                report.problems.append(f"vision frame {pending.frame} was never answered "
                                       f"(record at byte {record.offset})")
            try:
                pending = unpack_vision(record.payload)
            except VisionPacketError as err:
                report.problems.append(f"vision record at byte {record.offset}: {err}")
                pending = None
            report.vision_frames += 1
        elif record.kind is RecordKind.REFEREE:
            code = record.payload[0] if len(record.payload) == 1 else -1
            if code not in RefereeCommand._value2member_map_:
                report.problems.append(f"referee record at byte {record.offset}: "
                                       f"bad payload {record.payload.hex()}")
                continue
            state.apply(RefereeCommand(code))
            report.referee_calls += 1
        else:
            _check_output(report, engine, state, pending, record.payload, record.offset)
            pending = None
    return report


def _check_output(report: VerifyReport, engine: Any, state: MatchState,
                  pending: VisionPacket | None, actual: bytes, offset: int) -> None:
    seq = report.outputs
    stop = radio.encode_stop(seq)
    expected: bytes | None = None
    if pending is not None:
        try:
            expected, _ = engine_packet(engine, pending, state, seq)
        except (ValueError, ArithmeticError):
            expected = None  # the loop sent a stop for the same reason
    report.outputs += 1
    if expected is not None and actual == expected:
        report.engine_outputs += 1
    elif actual == stop:
        report.stop_outputs += 1
    else:
        report.mismatches += 1
        if report.first is None:
            report.first = Difference(seq, seq, offset,
                                      None if pending is None else pending.frame,
                                      stop if expected is None else expected, actual)
