"""Referee commands from the operator: codes, the UDP text codec and the console key map.

Codes 0..11 are the game states of docs/contracts.md (team-relative); 12 swaps
sides (the team now defends the other goal, so the match computer flips its
vision mirroring). Over UDP a command is one datagram holding its name in ASCII,
e.g. ``printf play | nc -u -w0 127.0.0.1 10007``; case and surrounding white
space are ignored.
"""

from __future__ import annotations

import enum
import socket

from firmware_bridge.vision_udp import bind_udp, parse_udp_address, udp_address

DEFAULT_ADDRESS = "udp://127.0.0.1:10007"
MAX_COMMAND_BYTES = 64


class RefereeCommand(enum.IntEnum):
    STOP = 0
    PLAY = 1
    KICKOFF_US = 2
    KICKOFF_THEM = 3
    PENALTY_US = 4
    PENALTY_THEM = 5
    FREE_KICK_US = 6
    FREE_KICK_THEM = 7
    FREE_BALL_US = 8
    FREE_BALL_THEM = 9
    GOAL_KICK_US = 10
    GOAL_KICK_THEM = 11
    SWAP_SIDES = 12

    @property
    def wire_name(self) -> str:
        """The contract's name: ``kickoff_us``, ``swap_sides``, ..."""
        return self.name.lower()

    @property
    def is_game_state(self) -> bool:
        """True for 0..11, which the engine takes as its game state."""
        return self is not RefereeCommand.SWAP_SIDES


class RefereeCodecError(ValueError):
    """A datagram or key that is not a referee command."""


_BY_NAME = {cmd.wire_name: cmd for cmd in RefereeCommand}


def encode_command(command: RefereeCommand) -> bytes:
    return RefereeCommand(command).wire_name.encode("ascii")


def decode_command(datagram: bytes) -> RefereeCommand:
    """The command a datagram names; RefereeCodecError for anything else."""
    if len(datagram) > MAX_COMMAND_BYTES:
        raise RefereeCodecError(f"referee datagram of {len(datagram)} bytes is too long")
    try:
        text = datagram.decode("ascii").strip().lower()
    except UnicodeDecodeError as err:
        raise RefereeCodecError("referee datagram is not ASCII") from err
    try:
        return _BY_NAME[text]
    except KeyError:
        raise RefereeCodecError(
            f"unknown referee command {text!r}; known: {', '.join(_BY_NAME)}"
        ) from None


# Terminal console: lower case = for us, upper case = for them. Space is the big
# red button: stop must be one key the operator cannot miss.
KEY_MAP: dict[str, RefereeCommand] = {
    " ": RefereeCommand.STOP,
    "s": RefereeCommand.STOP,
    "p": RefereeCommand.PLAY,
    "k": RefereeCommand.KICKOFF_US,
    "K": RefereeCommand.KICKOFF_THEM,
    "n": RefereeCommand.PENALTY_US,
    "N": RefereeCommand.PENALTY_THEM,
    "f": RefereeCommand.FREE_KICK_US,
    "F": RefereeCommand.FREE_KICK_THEM,
    "b": RefereeCommand.FREE_BALL_US,
    "B": RefereeCommand.FREE_BALL_THEM,
    "g": RefereeCommand.GOAL_KICK_US,
    "G": RefereeCommand.GOAL_KICK_THEM,
    "w": RefereeCommand.SWAP_SIDES,
}


def command_for_key(key: str) -> RefereeCommand | None:
    """The command a console key stands for, or None for an unmapped key."""
    return KEY_MAP.get(key)


def key_help() -> list[tuple[str, str]]:
    """(key, command name) pairs for the console's help line, in code order."""
    pairs = [("space" if k == " " else k, cmd.wire_name) for k, cmd in KEY_MAP.items()]
    return sorted(pairs, key=lambda kc: _BY_NAME[kc[1]].value)


class RefereeReceiver:
    """Non-blocking UDP socket for referee datagrams from scripts."""

    def __init__(self, address: str = DEFAULT_ADDRESS) -> None:
        self._sock = bind_udp(address)
        self.bad = 0

    @property
    def address(self) -> str:
        return udp_address(self._sock)

    def fileno(self) -> int:
        """The socket's descriptor, for select() (a loop or a test waiting on commands)."""
        return self._sock.fileno()

    def poll(self, limit: int = 100) -> list[RefereeCommand]:
        """Every command waiting, in arrival order; bad datagrams counted in ``bad``."""
        commands: list[RefereeCommand] = []
        for _ in range(limit):
            try:
                data = self._sock.recv(4096)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                self.bad += 1
                continue
            try:
                commands.append(decode_command(data))
            except RefereeCodecError:
                self.bad += 1
        return commands

    def close(self) -> None:
        self._sock.close()

    def __enter__(self) -> RefereeReceiver:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def send_command(command: RefereeCommand, address: str = DEFAULT_ADDRESS) -> None:
    """Send one command datagram (for scripts and tests)."""
    target = parse_udp_address(address)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.sendto(encode_command(command), target)
