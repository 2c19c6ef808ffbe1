"""Referee commands: codes agree with the contract, the text codec, the key map, UDP input."""

from __future__ import annotations

import re
import socket
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from waits import collect

from firmware_bridge.referee import (
    KEY_MAP,
    RefereeCodecError,
    RefereeCommand,
    RefereeReceiver,
    command_for_key,
    decode_command,
    encode_command,
    key_help,
    send_command,
)
from firmware_bridge.vision_udp import parse_udp_address

CONTRACTS = Path(__file__).resolve().parent.parent / "docs" / "contracts.md"


def test_codes_and_names_match_the_contract() -> None:
    rows = re.findall(r"^\| (\d+) \| `(\w+)` \|", CONTRACTS.read_text(), re.M)
    assert len(rows) == 12
    for code, name in rows:
        cmd = RefereeCommand(int(code))
        assert cmd.wire_name == name and cmd.is_game_state
    assert RefereeCommand.SWAP_SIDES == 12 and not RefereeCommand.SWAP_SIDES.is_game_state


@pytest.mark.parametrize("cmd", list(RefereeCommand))
def test_round_trip(cmd: RefereeCommand) -> None:
    assert decode_command(encode_command(cmd)) is cmd


@pytest.mark.parametrize("text", [b"PLAY", b" play\n", b"Play\r\n", b"\tplay  "])
def test_case_and_whitespace_ignored(text: bytes) -> None:
    assert decode_command(text) is RefereeCommand.PLAY


@pytest.mark.parametrize(
    "bad",
    [b"", b"\n", b"plya", b"kickoff", b"1", b"play stop", b"\xff\xfe", b"play" * 20,
     "pl\u00e4y".encode()],
)  # fmt: skip
def test_bad_datagrams_refused(bad: bytes) -> None:
    with pytest.raises(RefereeCodecError):
        decode_command(bad)


@given(st.binary(max_size=100))
def test_arbitrary_bytes_decode_or_refuse(data: bytes) -> None:
    # Tried: arbitrary datagrams; either a known command or RefereeCodecError, nothing else.
    try:
        cmd = decode_command(data)
    except RefereeCodecError:
        return
    assert data.decode("ascii").strip().lower() == cmd.wire_name


def test_key_map_reaches_every_command_once_per_key() -> None:
    assert set(KEY_MAP.values()) == set(RefereeCommand)
    assert all(len(k) == 1 for k in KEY_MAP)
    assert command_for_key(" ") is RefereeCommand.STOP
    assert command_for_key("k") is RefereeCommand.KICKOFF_US
    assert command_for_key("K") is RefereeCommand.KICKOFF_THEM
    assert command_for_key("x") is None
    # "us" is lower case, "them" upper case, for every paired situation.
    for key, cmd in KEY_MAP.items():
        if cmd.wire_name.endswith("_us"):
            assert KEY_MAP[key.upper()].wire_name == cmd.wire_name[:-3] + "_them"
    names = [name for _, name in key_help()]
    assert names[0] == "stop" and "swap_sides" in names


def test_udp_channel_on_loopback() -> None:
    # Tried: good and bad datagrams from a script, in order; the bad one counted, not raised.
    with RefereeReceiver("udp://127.0.0.1:0") as rx:
        assert rx.poll() == []
        send_command(RefereeCommand.KICKOFF_US, rx.address)
        send_command(RefereeCommand.PLAY, rx.address)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(b"nonsense", parse_udp_address(rx.address))
        send_command(RefereeCommand.STOP, rx.address)
        got = collect(rx.poll, 3, rx)
        assert got == [RefereeCommand.KICKOFF_US, RefereeCommand.PLAY, RefereeCommand.STOP]
        assert rx.bad == 1
