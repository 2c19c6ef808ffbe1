"""The operator's console: referee keys, the UDP referee channel and the match display.

Keys (``referee.KEY_MAP``; lower case = for us, upper case = for them): space
or ``s`` stop, ``p`` play, ``k``/``K`` kick-off, ``n``/``N`` penalty, ``f``/``F``
free kick, ``b``/``B`` free ball, ``g``/``G`` goal kick, ``w`` swap sides.
Console-only keys keep the score on the display: ``+`` we scored, ``-`` they
scored, ``u`` undo the last goal. Ctrl-C ends the program (robots get stop
packets first). The same referee commands arrive over UDP from scripts
(``printf play | nc -u -w0 127.0.0.1 10007``).

Without a terminal on stdin (CI, a service) keys are off and only UDP commands
count; without a terminal on stdout the display is a plain status line every
few seconds on stderr instead of the rich Live panel.

Drawing never holds up a frame: ``show`` (called by the frame loop after each
tick) only takes the loop's status snapshot when a refresh is due and hands it to
a drawing thread, newest first; a terminal that is slow or stuck (a paused
``ssh``, a full pipe) costs snapshots (``draws_skipped``), never frames, and an
error while drawing is shown in the next status it manages to draw.
"""

from __future__ import annotations

import dataclasses
import math
import os
import select
import sys
import threading
import time
from collections.abc import Callable
from typing import IO, Any

from firmware_bridge.frameloop import LoopStatus
from firmware_bridge.referee import RefereeCommand, RefereeReceiver, command_for_key, key_help

ACTION_NAMES = {0: "-", 1: "shoot", 2: "dribble", 3: "pass", 4: "intercept", 5: "clear",
                6: "mark"}  # fmt: skip
SCORE_KEYS = {"+": "us", "=": "us", "-": "them", "u": "undo"}
DISPLAY_MODES = ("auto", "live", "plain", "off")
LIVE_REFRESH_S = 0.25
PLAIN_REFRESH_S = 5.0


class TerminalKeys:
    """Single key presses from a terminal in cbreak mode (Ctrl-C still signals)."""

    def __init__(self, stream: IO[str] | None = None) -> None:
        import termios
        import tty

        self._stream = stream or sys.stdin
        self._fd = self._stream.fileno()
        self._termios = termios
        self._saved = termios.tcgetattr(self._fd)
        tty.setcbreak(self._fd)

    def read(self) -> str:
        """Every key waiting now, never blocking."""
        chars = []
        while select.select([self._fd], [], [], 0)[0]:
            data = os.read(self._fd, 64)
            if not data:
                break
            chars.append(data.decode("utf-8", errors="ignore"))
        return "".join(chars)

    def close(self) -> None:
        self._termios.tcsetattr(self._fd, self._termios.TCSADRAIN, self._saved)


def stdin_is_terminal() -> bool:
    try:
        return sys.stdin is not None and sys.stdin.isatty()
    except (ValueError, OSError):  # closed or detached stdin
        return False


class Console:
    """Referee source for the frame loop (``poll``) and the display (``show``).

    ``keys``: a callable returning the keys pressed since the last call, or None
    for no keyboard (the default picks a terminal if stdin is one).
    ``referee_address``: the UDP channel, or None for none.
    """

    def __init__(
        self,
        referee_address: str | None = None,
        *,
        keys: Callable[[], str] | None | str = "auto",
        display: str = "auto",
        out: IO[str] | None = None,
        clock: Callable[[], float] = time.monotonic,
        draw_thread: bool = True,
        refresh_s: float | None = None,
    ) -> None:
        if display not in DISPLAY_MODES:
            raise ValueError(f"display must be one of {DISPLAY_MODES}, got {display!r}")
        self._terminal: TerminalKeys | None = None
        if keys == "auto":
            if stdin_is_terminal():
                self._terminal = TerminalKeys()
                keys = self._terminal.read
            else:
                keys = None
        assert not isinstance(keys, str)
        self._keys = keys
        self.udp = RefereeReceiver(referee_address) if referee_address else None
        self.score = [0, 0]
        self._goals: list[int] = []
        self.last_command = ""
        self.ignored_keys = 0
        self._out = out or sys.stderr
        self._clock = clock
        if display == "auto":
            display = "live" if _is_terminal(sys.stdout) else "plain"
        self.display = display
        self._live: Any = None
        self._next_show = -math.inf
        self._draw_thread = draw_thread
        self._refresh_s = refresh_s  # None: the display mode's own (0.25 s live, 5 s plain)
        self._cv = threading.Condition()
        self._pending: LoopStatus | None = None
        self._drawing = False
        self._stopping = False
        self._drawer: threading.Thread | None = None
        self.draws = 0  # snapshots drawn
        self.draws_skipped = 0  # snapshots replaced by a newer one before they were drawn
        self.draw_error = ""

    @property
    def keyboard(self) -> bool:
        return self._keys is not None

    # --- input -----------------------------------------------------------------

    def handle_key(self, key: str) -> RefereeCommand | None:
        """One key: a referee command to apply, a score change (None), or ignored."""
        command = command_for_key(key)
        if command is not None:
            self.last_command = f"key {key!r}: {command.wire_name}"
            return command
        what = SCORE_KEYS.get(key)
        if what in ("us", "them"):
            team = 0 if what == "us" else 1
            self.score[team] += 1
            self._goals.append(team)
            self.last_command = f"goal {what}"
        elif what == "undo" and self._goals:
            self.score[self._goals.pop()] -= 1
            self.last_command = "undo goal"
        elif not key.isspace():
            self.ignored_keys += 1
        return None

    def poll(self) -> list[RefereeCommand]:
        """Commands from the keyboard, then from UDP, in arrival order within each."""
        commands: list[RefereeCommand] = []
        if self._keys is not None:
            for key in self._keys():
                command = self.handle_key(key)
                if command is not None:
                    commands.append(command)
        if self.udp is not None:
            received = self.udp.poll()
            if received:
                self.last_command = f"udp: {received[-1].wire_name}"
            commands += received
        return commands

    # --- display ---------------------------------------------------------------

    def show(self, status: Callable[[], LoopStatus]) -> None:
        """Refresh the display if it is due (called by the loop after each tick): the
        snapshot is taken here, the drawing happens on the drawing thread."""
        if self.display == "off":
            return
        now = self._clock()
        if now < self._next_show:
            return
        default = LIVE_REFRESH_S if self.display == "live" else PLAIN_REFRESH_S
        self._next_show = now + (self._refresh_s if self._refresh_s is not None else default)
        snapshot = status()
        if not self._draw_thread:
            self._draw_safely(snapshot)
            return
        with self._cv:
            if self._pending is not None:
                self.draws_skipped += 1
            self._pending = snapshot
            self._cv.notify_all()
        if self._drawer is None:
            self._drawer = threading.Thread(target=self._draw_loop, name="console-draw",
                                            daemon=True)
            self._drawer.start()

    def wait_drawn(self, timeout: float = 5.0) -> bool:
        """Block until the drawing thread has drawn every snapshot handed to it (tests)."""
        with self._cv:
            return self._cv.wait_for(lambda: self._pending is None and not self._drawing,
                                     timeout)

    def _draw_loop(self) -> None:
        while True:
            with self._cv:
                self._cv.wait_for(lambda: self._pending is not None or self._stopping)
                if self._pending is None:
                    return
                snapshot, self._pending = self._pending, None
                self._drawing = True
            self._draw_safely(snapshot)
            with self._cv:
                self._drawing = False
                self._cv.notify_all()

    def _draw_safely(self, snapshot: LoopStatus) -> None:
        if self.draw_error:
            snapshot = dataclasses.replace(snapshot, display_error=self.draw_error)
        try:
            self._draw(snapshot)
        except Exception as err:  # noqa: BLE001 - a display must never end the match
            self.draw_error = f"display failed: {type(err).__name__}: {err}"
        else:
            self.draws += 1

    def _draw(self, snapshot: LoopStatus) -> None:
        if self.display == "live":
            if self._live is None:
                from rich.live import Live

                self._live = Live(render_status(snapshot, self), auto_refresh=False,
                                  transient=False)
                self._live.start()
            self._live.update(render_status(snapshot, self), refresh=True)
        else:
            print(status_line(snapshot, self.score), file=self._out, flush=True)

    def close(self, timeout: float = 1.0) -> None:
        """Stop drawing (waits at most ``timeout`` s for a draw in progress: a stuck
        terminal does not hold up the exit) and release the terminal and the socket."""
        stuck = False
        if self._drawer is not None:
            with self._cv:
                self._stopping = True
                self._pending = None
                self._cv.notify_all()
            self._drawer.join(timeout)
            stuck = self._drawer.is_alive()
            self._drawer = None
        if self._live is not None and not stuck:
            self._live.stop()
            self._live = None
        if self._terminal is not None:
            self._terminal.close()
            self._terminal = None
        if self.udp is not None:
            self.udp.close()
            self.udp = None


def _is_terminal(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def _ms(value: float) -> str:
    return "-" if not math.isfinite(value) else f"{value:.2f} ms"


def status_line(s: LoopStatus, score: list[int]) -> str:
    """One line for logs and terminals without a live display."""
    age = "never" if not math.isfinite(s.vision_age_s) else f"{s.vision_age_s * 1e3:.0f} ms"
    watch = f" STOPPED({s.watchdog})" if s.watchdog else ""
    return (f"[{s.game_state} side={s.side} score {score[0]}:{score[1]}] "
            f"frames={s.frames} {s.frame_rate_hz:.1f} Hz p50={_ms(s.frame_ms_p50)} "
            f"p99={_ms(s.frame_ms_p99)} vision age={age} bad={s.vision_bad} "
            f"link={s.link_state} dropped={s.link_dropped}{watch} actions="
            + ",".join(ACTION_NAMES.get(a, str(a)) for a in s.actions))


def render_status(s: LoopStatus, console: Console | None = None) -> Any:
    """The rich renderable of the display: match, timing, vision, link, robots, keys."""
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    score = console.score if console is not None else [0, 0]
    head = Table.grid(padding=(0, 2))
    head.add_row(Text(f"state {s.game_state.upper()}", style="bold"),
                 f"we defend {s.side}", Text(f"score {score[0]} : {score[1]}", style="bold"))
    if s.watchdog:
        head.add_row(Text(f"ROBOTS STOPPED: {s.watchdog}", style="bold white on red"), "", "")
    health = Table(title="health", show_header=False, box=None)
    age = "never" if not math.isfinite(s.vision_age_s) else f"{s.vision_age_s * 1e3:.0f} ms ago"
    health.add_row("frame rate", f"{s.frame_rate_hz:.1f} Hz ({s.frames} frames)")
    health.add_row("frame time", f"p50 {_ms(s.frame_ms_p50)}  p99 {_ms(s.frame_ms_p99)}")
    health.add_row("vision", f"last fresh {age}; bad {s.vision_bad}, stale {s.vision_stale}, "
                   f"watchdog trips {s.watchdog_trips}")
    link_style = "green" if s.link_state == "up" else "bold red"
    health.add_row("radio link", Text(f"{s.link_state}  errors {s.link_errors} reopens "
                                      f"{s.link_reopens} dropped {s.link_dropped} "
                                      f"{s.link_last_error}", style=link_style))
    stops = ", ".join(f"{k} {v}" for k, v in s.stops.items()) or "none"
    health.add_row("stop packets", f"{stops}; engine errors {s.engine_errors}")
    if s.log_error:
        health.add_row("match log", Text(s.log_error, style="bold red"))
    if s.display_error:
        health.add_row("display", Text(s.display_error, style="bold red"))
    robots = Table(title="robots", box=None)
    for column in ("robot", "action", "left mm/s", "right mm/s"):
        robots.add_column(column)
    for i, (action, (left, right)) in enumerate(zip(s.actions, s.wheels, strict=True)):
        name = "keeper" if i == 0 else str(i)
        robots.add_row(name, ACTION_NAMES.get(action, str(action)), str(left), str(right))
    keys = "  ".join(f"{k}={name}" for k, name in key_help()) + "  +/-/u=score  ctrl-c=quit"
    parts: list[Any] = [head, health, robots, Text(keys, style="dim")]
    if console is not None and console.last_command:
        parts.append(Text(f"last: {console.last_command}", style="dim"))
    if console is not None and not console.keyboard:
        parts.append(Text("no terminal on stdin: UDP referee commands only", style="yellow"))
    return Group(*parts)
