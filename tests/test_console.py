"""Operator console: keys, the UDP channel, working without a TTY, the display."""

from __future__ import annotations

import dataclasses
import io
import os
import pty
import threading

from rich.console import Console as RichConsole
from waits import wait_readable

from engine_c import Engine
from firmware_bridge.console import Console, TerminalKeys, render_status, status_line
from firmware_bridge.frameloop import FrameLoop
from firmware_bridge.referee import KEY_MAP, RefereeCommand, send_command
from tests.test_frameloop import Clock, FakeTransport, FakeVision, decode, frame, make_loop


def text_of(renderable: object) -> str:
    out = RichConsole(file=io.StringIO(), width=160, color_system=None)
    out.print(renderable)
    return out.file.getvalue()  # type: ignore[attr-defined]


def test_every_referee_key_gives_its_command() -> None:
    console = Console(keys=None, display="off")
    for key, command in KEY_MAP.items():
        assert console.handle_key(key) is command
    assert console.handle_key("x") is None and console.ignored_keys == 1


def test_score_keys_and_undo() -> None:
    console = Console(keys=None, display="off")
    for key in "++-":
        assert console.handle_key(key) is None
    assert console.score == [2, 1]
    console.handle_key("u")
    assert console.score == [2, 0]
    console.handle_key("u")
    console.handle_key("u")
    console.handle_key("u")  # nothing left to undo
    assert console.score == [0, 0]


def test_keys_then_udp_commands_in_order() -> None:
    pressed = ["kp", "", "wK"]
    console = Console("udp://127.0.0.1:0", keys=lambda: pressed.pop(0) if pressed else "",
                      display="off")
    try:
        assert console.udp is not None
        send_command(RefereeCommand.FREE_BALL_THEM, console.udp.address)
        send_command(RefereeCommand.GOAL_KICK_US, console.udp.address)
        assert wait_readable(console.udp)  # both queued (tests/waits.py)
        assert console.poll() == [RefereeCommand.KICKOFF_US, RefereeCommand.PLAY,
                                  RefereeCommand.FREE_BALL_THEM, RefereeCommand.GOAL_KICK_US]
        assert console.poll() == []
        assert console.poll() == [RefereeCommand.SWAP_SIDES, RefereeCommand.KICKOFF_THEM]
    finally:
        console.close()


def test_without_a_tty_only_udp_commands() -> None:
    # pytest gives no terminal on stdin, like CI and a service.
    console = Console("udp://127.0.0.1:0", display="off")
    try:
        assert not console.keyboard
        assert console.udp is not None
        send_command(RefereeCommand.PENALTY_US, console.udp.address)
        assert wait_readable(console.udp)
        assert console.poll() == [RefereeCommand.PENALTY_US]
        assert "UDP referee commands only" in text_of(render_status(make_loop()[0].status(),
                                                                    console))
    finally:
        console.close()


def test_terminal_keys_from_a_pseudo_terminal() -> None:
    master, slave = pty.openpty()
    stream = os.fdopen(slave, "r")
    try:
        keys = TerminalKeys(stream)
        os.write(master, b"p w")
        assert wait_readable(stream)  # a pty's bytes are there once readable
        assert keys.read() == "p w"
        assert keys.read() == ""
        keys.close()
    finally:
        stream.close()
        os.close(master)


def test_display_shows_what_matters_at_the_field() -> None:
    loop, vision, _, clock = make_loop(game_state=RefereeCommand.PLAY)
    for n in range(1, 40):
        vision.put(frame(n))
        loop.tick()
        clock.t += 1 / 60
    console = Console(keys=None, display="off")
    console.handle_key("+")
    text = text_of(render_status(loop.status(), console))
    for needle in ("PLAY", "score 1 : 0", "frame rate", "p50", "p99", "vision", "radio link",
                   "up", "keeper", "space=stop"):
        assert needle in text, needle
    assert any(name in text for name in ("shoot", "dribble", "pass", "intercept", "clear",
                                         "mark"))
    clock.t += 1.0  # vision lost
    loop.tick()
    stopped = text_of(render_status(loop.status(), console))
    assert "ROBOTS STOPPED: no fresh vision" in stopped


def test_plain_display_prints_a_status_line() -> None:
    out = io.StringIO()
    t = [0.0]
    console = Console(keys=None, display="plain", out=out, clock=lambda: t[0])
    loop, *_ = make_loop()
    console.show(loop.status)
    assert console.wait_drawn()
    console.show(loop.status)  # not due yet
    t[0] += 10
    console.show(loop.status)
    assert console.wait_drawn()
    console.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == 2 and "vision age=never" in lines[0] and "STOPPED" in lines[0]
    assert status_line(loop.status(), [0, 0]).startswith("[stop side=left")


def test_live_display_starts_refreshes_and_stops() -> None:
    t = [0.0]
    console = Console(keys=None, display="live", clock=lambda: t[0])
    loop, *_ = make_loop()
    console.show(loop.status)
    t[0] += 1
    console.show(loop.status)
    assert console.wait_drawn()
    assert console._live is not None  # noqa: SLF001
    console.close()
    assert console._live is None  # noqa: SLF001


class StuckOut(io.StringIO):
    """A terminal that cannot take output: every write blocks until released."""

    def __init__(self) -> None:
        super().__init__()
        self.release = threading.Event()
        self.entered = threading.Event()

    def write(self, text: str) -> int:
        self.entered.set()
        self.release.wait(30)
        return super().write(text)


def test_a_console_that_cannot_draw_does_not_hold_up_frames() -> None:
    """Tried: the display's output blocks for good in the first draw (a paused terminal).
    The frame loop goes on at 60 Hz on a fake clock for 20 s, answering every frame, each
    tick's show() returns, the snapshots pile up as skipped (newest kept), and close()
    gives up on the stuck drawing thread after its timeout instead of hanging."""
    clock = Clock()
    out = StuckOut()
    console = Console(keys=None, display="plain", out=out, clock=clock)
    vision, transport = FakeVision(), FakeTransport()
    loop = FrameLoop(Engine(), transport, vision, game_state=RefereeCommand.PLAY, clock=clock)
    for n in range(1, 1201):
        vision.put(frame(n))
        loop.tick()
        console.show(loop.status)
        clock.t += 1 / 60
        if n == 1:
            assert out.entered.wait(5.0), "the drawing thread is stuck in its first write"
    assert loop.counters.frames == 1200 and len(transport.written) == 1200
    assert all(not decode(d).stop_all for d in transport.written), "commands kept flowing"
    assert console.draws == 0 and console.draws_skipped >= 1
    console.close(timeout=0.05)
    out.release.set()


def test_a_display_error_is_shown_not_raised() -> None:
    """Tried: the display's output raises on every write (a closed pipe): show() never
    raises, the loop goes on, and once output works again the error is on the display."""
    class Broken(io.StringIO):
        broken = True

        def write(self, text: str) -> int:
            if self.broken:
                raise OSError(32, "Broken pipe")
            return super().write(text)

    clock, out = Clock(), Broken()
    console = Console(keys=None, display="plain", out=out, clock=clock, draw_thread=False)
    loop = FrameLoop(Engine(), FakeTransport(), FakeVision(), clock=clock)
    console.show(loop.status)
    assert console.draws == 0 and "Broken pipe" in console.draw_error
    out.broken = False
    clock.t += 10
    console.show(loop.status)
    assert console.draws == 1
    assert "display failed: BrokenPipeError" in text_of(render_status(
        dataclasses.replace(loop.status(), display_error=console.draw_error), console))
    console.close()
