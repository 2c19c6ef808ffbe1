"""`mirosot replay --verify / --out`: identical logs pass, every kind of tampering is found."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest

from engine_c import default_tables
from firmware_bridge import radio
from firmware_bridge.draw_log import write_html
from firmware_bridge.frameloop import engine_version
from firmware_bridge.matchlog import MatchLogWriter, RecordKind, encode_record, read_log
from firmware_bridge.referee import RefereeCommand
from firmware_bridge.replay import TablesMismatch, verify
from mirosot.cli import main
from tests.test_frameloop import FakeReferee, frame, make_loop


def record_match(path: Path, frames: int = 60, tables: bytes | None = None) -> Path:
    tables = tables if tables is not None else default_tables()
    log = MatchLogWriter(path, hashlib.sha256(tables).digest(), engine_version())
    referee = FakeReferee()
    loop, vision, transport, clock = make_loop(log=log, referee=referee)
    for n in range(1, frames + 1):
        if n == 5:
            referee.queue.append(RefereeCommand.KICKOFF_US)
        if n == 20:
            referee.queue.append(RefereeCommand.PLAY)
        if n == 40:
            referee.queue.append(RefereeCommand.SWAP_SIDES)
        if n == 30:
            clock.t += 0.25  # vision gap: watchdog stops
            loop.tick()
        vision.put(frame(n))
        loop.tick()
        clock.t += 1 / 60
    log.close()
    return path


def rewrite_output(src: Path, dst: Path, index: int, new_payload: bytes) -> None:
    """Copy a log with output record ``index`` replaced (a valid record, good CRC)."""
    data = src.read_bytes()
    read = read_log(src)
    outputs = [r for r in read.records if r.kind is RecordKind.OUTPUT]
    target = outputs[index]
    end = target.offset + 11 + len(target.payload) + 4
    dst.write_bytes(data[: target.offset] + encode_record(RecordKind.OUTPUT, target.t, new_payload)
                    + data[end:])


def test_a_recorded_match_verifies(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = record_match(tmp_path / "m.mlog")
    report = verify(path, default_tables())
    assert report.identical
    assert report.engine_outputs == 60 and report.stop_outputs >= 1
    assert report.referee_calls == 3
    assert main(["replay", str(path), "--verify"]) == 0
    assert "IDENTICAL" in capsys.readouterr().out


@pytest.mark.parametrize("index", [0, 17, 59])
def test_a_changed_output_byte_is_the_first_difference(tmp_path: Path, index: int,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    path = record_match(tmp_path / "m.mlog")
    outputs = [r for r in read_log(path).records if r.kind is RecordKind.OUTPUT]
    (original,) = radio.Decoder().feed(outputs[index].payload)
    wheels = original.wheels.astype(int).copy()
    wheels[2, 1] += 1  # one mm/s on one wheel, re-encoded with a valid CRC
    bad = tmp_path / "bad.mlog"
    rewrite_output(path, bad, index, radio.encode(wheels, original.seq, original.flags))
    report = verify(bad, default_tables())
    assert not report.identical and report.mismatches == 1
    assert report.first is not None and report.first.output_index == index
    assert main(["replay", str(bad), "--verify"]) == 1
    out = capsys.readouterr().out
    assert f"first difference at output #{index}" in out and "DIFFERENT" in out


def test_an_engine_packet_replaced_by_a_wrong_seq_stop_is_found(tmp_path: Path) -> None:
    path = record_match(tmp_path / "m.mlog")
    bad = tmp_path / "bad.mlog"
    rewrite_output(path, bad, 10, radio.encode_stop(11))  # a stop, but the seq is wrong
    assert verify(bad, default_tables()).mismatches == 1


def test_other_tables_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = record_match(tmp_path / "m.mlog")
    other = bytearray(default_tables())
    other[-1] ^= 1
    with pytest.raises(TablesMismatch, match="SHA-256"):
        verify(path, bytes(other))
    (tmp_path / "other.bin").write_bytes(bytes(other))
    assert main(["replay", str(path), "--verify", "--tables", str(tmp_path / "other.bin")]) == 2
    assert "--tables" in capsys.readouterr().err


def test_tables_file_named_by_the_log_is_used(tmp_path: Path) -> None:
    tables = tmp_path / "team.bin"
    tables.write_bytes(default_tables())
    path = record_match(tmp_path / "m.mlog", frames=10, tables=tables.read_bytes())
    assert main(["replay", str(path), "--verify", "--tables", str(tables)]) == 0


def test_truncated_at_every_cut_keeps_the_whole_records(tmp_path: Path) -> None:
    path = record_match(tmp_path / "m.mlog", frames=8)
    data = path.read_bytes()
    full = read_log(path)
    header = full.header.size
    for cut in range(header, len(data), 7):
        p = tmp_path / "cut.mlog"
        p.write_bytes(data[:cut])
        report = verify(p, default_tables())
        assert report.identical, (cut, report.summary())
        whole = [r for r in full.records if r.offset + 15 + len(r.payload) <= cut]
        assert report.outputs == sum(r.kind is RecordKind.OUTPUT for r in whole)
        if cut not in [r.offset for r in full.records]:
            assert report.stopped_at is not None and report.stopped_at <= cut


def test_unreadable_logs_are_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "junk.mlog").write_bytes(b"hello")
    assert main(["replay", str(tmp_path / "junk.mlog"), "--verify"]) == 2
    assert main(["replay", str(tmp_path / "missing.mlog"), "--verify"]) == 2
    assert main(["replay", str(tmp_path / "junk.mlog")]) == 2, "needs --verify or --out"
    assert "match log" in capsys.readouterr().err


def test_html_replay(tmp_path: Path) -> None:
    path = record_match(tmp_path / "m.mlog", frames=30)
    out = write_html(path, tmp_path / "html", default_tables())
    page = out.read_text()
    assert out.name == "replay.html" and "<canvas" in page and "kickoff_us" in page
    assert main(["replay", str(path), "--out", str(tmp_path / "cli")]) == 0
    assert (tmp_path / "cli" / "replay.html").exists()
    empty = tmp_path / "empty.mlog"
    MatchLogWriter(empty, b"\0" * 32, "x").close()
    with pytest.raises(ValueError, match="no vision frame"):
        write_html(empty, tmp_path / "e")


def test_engine_version_names_the_sources_the_library_was_built_from() -> None:
    """The log header's identity comes from the loaded library (recorded at build time),
    and for a fresh build it is the hash of the engine sources in this tree."""
    from engine_c.build_engine import sources_sha256

    version = engine_version()
    assert version.startswith("mirosot-masrl ")
    assert version.endswith(f" engine_c-src {sources_sha256()[:16]}")
