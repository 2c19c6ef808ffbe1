"""Serial transports: loop://, socket:// to a local server, pty ports, back-off, faults.

Only loopback addresses; every wait is bounded.
"""

from __future__ import annotations

import os
import pty
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import serial
from waits import wait_readable

from firmware_bridge import radio
from firmware_bridge.transport import LinkState, SerialTransport, run_now

WHEELS = np.arange(10).reshape(5, 2) * 10


def wait_until(condition: Any, timeout: float = 5.0, step: float = 0.01) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(step)
    return bool(condition())


class TcpSink:
    """A one-connection-at-a-time TCP server on 127.0.0.1 that keeps what it receives."""

    def __init__(self, port: int = 0) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.bind(("127.0.0.1", port))
        self.sock.listen(1)
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.received = bytearray()
        self.connections = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except (TimeoutError, OSError):
                continue
            self.connections += 1
            conn.settimeout(0.05)
            with conn:
                while not self._stop.is_set():
                    try:
                        data = conn.recv(4096)
                    except TimeoutError:
                        continue
                    except OSError:
                        break
                    if not data:
                        break
                    self.received += data

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.sock.close()


@pytest.fixture
def sink() -> Iterator[TcpSink]:
    server = TcpSink()
    yield server
    server.stop()


@pytest.mark.parametrize("write_thread", [True, False])
def test_loop_url_round_trip(write_thread: bool) -> None:
    # Tried: radio packets through pyserial's loop://, read back and decoded; one packet
    # per frame: the writer thread has written each before the next (flush waits for it)
    with SerialTransport("loop://", write_thread=write_thread) as link:
        assert link.state is LinkState.UP
        for seq in range(5):
            assert link.write(radio.encode(WHEELS, seq))
            assert link.flush()
        decoder = radio.Decoder()
        packets = decoder.feed(link.read())
        assert [p.seq for p in packets] == [0, 1, 2, 3, 4]
        assert link.stats.writes_ok == 5 and link.stats.bytes_written == 5 * radio.WIRE_LEN
    assert link.state is LinkState.CLOSED
    assert not link.write(b"\x00")  # closed by the caller: refused, no exception


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"url": "bogus://x"}, "protocol"),
        ({"url": "loop://", "baudrate": 0}, "baudrate"),
        ({"url": "loop://", "write_timeout": 0}, "write_timeout"),
        ({"url": "loop://", "backoff_initial": 3.0, "backoff_max": 1.0}, "backoff"),
        ({"url": "loop://", "timeouts_before_down": 0}, "timeouts_before_down"),
    ],
)
def test_configuration_errors_raise(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        SerialTransport(**kwargs)


def test_socket_url_to_local_server(sink: TcpSink) -> None:
    # Tried: the simulator's virtual radio, socket://127.0.0.1:PORT.
    with SerialTransport(f"socket://127.0.0.1:{sink.port}") as link:
        assert link.state is LinkState.UP
        wire = b"".join(radio.encode(WHEELS, seq) for seq in range(10))
        assert link.write(wire)
        assert wait_until(lambda: len(sink.received) >= len(wire))
    assert [p.seq for p in radio.Decoder().feed(bytes(sink.received))] == list(range(10))


def test_missing_port_starts_down_and_backs_off() -> None:
    # Tried: a robot radio that is not plugged in (closed TCP port on loopback), with a
    # fake clock; attempts must follow 0.05, 0.1, 0.2, 0.4 (capped) s and writes must
    # return at once in between.
    probe = socket.socket()
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    now = [100.0]
    attempts: list[float] = []

    def opener(url: str, **kwargs: Any) -> Any:
        if not kwargs.get("do_not_open"):
            attempts.append(now[0])
        return serial.serial_for_url(url, **kwargs)

    link = SerialTransport(
        f"socket://127.0.0.1:{port}",
        backoff_initial=0.05,
        backoff_max=0.4,
        clock=lambda: now[0],
        opener=opener,
        spawn=run_now,  # the schedule on the fake clock; the helper thread is tested below
    )
    assert link.state is LinkState.DOWN and "open" in link.stats.last_error
    for _ in range(400):  # 4 s of 10 ms frames
        now[0] = round(now[0] + 0.01, 6)
        assert not link.write(b"\x00")
    gaps = [b - a for a, b in zip(attempts, attempts[1:], strict=False)]
    expected = [0.05, 0.1, 0.2] + [0.4] * (len(gaps) - 3)
    assert len(gaps) >= 8
    # Each attempt happens at the first 10 ms poll at or after its due time.
    assert all(e - 1e-9 <= g < e + 0.01 + 1e-9 for g, e in zip(gaps, expected, strict=True))
    assert link.state is LinkState.DOWN and link.stats.reopens == 0
    assert 0.0 <= link.next_attempt_in <= 0.4


def test_port_vanishes_and_comes_back() -> None:
    # Tried: the socket:// server closed mid-match (link must go DOWN without raising)
    # and restarted on the same port (link must come back UP by itself; the caller's
    # loop keeps calling write() all along).
    server = TcpSink()
    port = server.port
    link = SerialTransport(f"socket://127.0.0.1:{port}", backoff_initial=0.02, backoff_max=0.1)
    try:
        assert link.write(radio.encode(WHEELS, 0))
        assert wait_until(lambda: server.connections == 1 and len(server.received) > 0)
        server.stop()
        seq = 1

        def keep_writing_until(state: LinkState) -> bool:
            nonlocal seq
            link.write(radio.encode(WHEELS, seq))
            seq += 1
            return link.state is state

        assert wait_until(lambda: keep_writing_until(LinkState.DOWN))
        assert link.stats.errors >= 1
        server = TcpSink(port)
        assert wait_until(lambda: keep_writing_until(LinkState.UP))
        assert link.stats.reopens >= 1
        marker = radio.encode(WHEELS, 60000)
        assert link.flush() and link.write(marker)
        assert wait_until(lambda: marker in bytes(server.received))
    finally:
        link.close()
        server.stop()


def _pty() -> tuple[int, int, str]:
    master, slave = pty.openpty()
    return master, slave, os.ttyname(slave)


def test_slow_port_write_timeout() -> None:
    # Tried: a real tty (pty) whose other end never reads: writes must give up after the
    # write timeout (state SLOW), a few timeouts in a row take the link DOWN, and once the
    # other end drains it the link reopens.
    master, slave, name = _pty()
    link = SerialTransport(name, baudrate=57600, write_timeout=0.05, backoff_initial=0.02,
                           timeouts_before_down=3, write_thread=False)  # fmt: skip
    try:
        assert link.state is LinkState.UP
        chunk = b"\x55" * 4096
        for _ in range(200):  # the pty buffer fills after some kB
            if not link.write(chunk):
                break
        assert link.state is LinkState.SLOW and link.stats.write_timeouts == 1
        assert not link.write(chunk) and not link.write(chunk)
        assert link.state is LinkState.DOWN and "timeouts" in link.stats.last_error
        os.set_blocking(master, False)

        def drained() -> bool:
            try:
                while os.read(master, 65536):
                    pass
            except BlockingIOError:
                pass
            return link.poll() is LinkState.UP

        assert wait_until(drained)
        assert link.write(b"\x00ok\x00")
    finally:
        link.close()
        os.close(master)
        os.close(slave)


def test_tty_vanishes() -> None:
    # Tried: a USB radio unplugged (the pty closed under the open port): write must fail
    # without raising, the link goes DOWN, and reopening keeps failing politely.
    master, slave, name = _pty()
    link = SerialTransport(name, backoff_initial=0.01, backoff_max=0.02)
    assert link.write(b"\x00")
    os.close(master)
    os.close(slave)
    assert wait_until(lambda: (link.write(b"\x00x\x00") or True) and link.state is LinkState.DOWN)
    assert wait_until(lambda: link.poll() is LinkState.DOWN and link.stats.reopen_attempts >= 2)
    assert link.state is LinkState.DOWN and link.read() == b""
    link.close()


def test_spy_url_dumps_traffic(tmp_path: Path) -> None:
    # Tried: spy:// over a real tty, writing a hex dump of what was sent.
    master, slave, name = _pty()
    dump = tmp_path / "radio.txt"
    try:
        with SerialTransport(f"spy://{name}?file={dump}") as link:
            assert link.write(radio.encode_stop(1))
            assert os.read(master, 64) == radio.encode_stop(1)
        text = dump.read_text()
        assert "TX" in text and "00 03 01 01" in text
    finally:
        os.close(master)
        os.close(slave)


def test_tty_vanishes_and_comes_back(tmp_path: Path) -> None:
    """Tried: a USB radio unplugged and plugged back in, on real ttys. The port name is a
    symlink (as udev's /dev/serial/by-id/... names are) to a pty; unplugging closes the
    pty and removes the link, plugging in makes a new pty (another /dev/pts number) and
    points the link at it. The transport goes DOWN without raising, reopens by itself on
    its helper thread, and the bytes written after that arrive on the new pty."""
    link_name = tmp_path / "ttyRADIO"
    master, slave, name = _pty()
    link_name.symlink_to(name)
    link = SerialTransport(str(link_name), backoff_initial=0.01, backoff_max=0.02)
    try:
        assert link.write(b"\x00before\x00") and link.flush()
        assert os.read(master, 64) == b"\x00before\x00"
        os.close(master)  # unplugged: the device is gone, and so is its name
        os.close(slave)
        link_name.unlink()
        assert wait_until(lambda: (link.write(b"\x00x\x00") or True)
                          and link.state is LinkState.DOWN)
        assert "write" in link.stats.last_error or "open" in link.stats.last_error
        master, slave, name = _pty()  # plugged back in
        link_name.symlink_to(name)
        assert wait_until(lambda: link.poll() is LinkState.UP)
        assert link.stats.reopens == 1 and link.stats.dropped >= 1
        assert link.write(b"\x00after\x00") and link.flush()
        assert wait_readable(master) and os.read(master, 64) == b"\x00after\x00"
    finally:
        link.close()
        os.close(master)
        os.close(slave)
