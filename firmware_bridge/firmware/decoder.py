"""Python face of the C robot-side decoder (``radio_decoder.c``), for host tests.

``CDecoder`` has the same ``feed`` interface as ``firmware_bridge.radio.Decoder``
so the two can be driven with the same byte streams; ``RobotReceiver`` is one
robot's firmware view: bytes in, motor set-points out, watchdog ticks.
"""

from __future__ import annotations

import numpy as np

from firmware_bridge.radio import RadioPacket

try:
    from firmware_bridge.firmware._decoder import ffi, lib
except ImportError as err:  # pragma: no cover - depends on the build
    raise ImportError(
        "the C radio decoder is not built; run "
        "`.venv/bin/python firmware_bridge/firmware/build_decoder.py` from the repo root "
        "(or `pip install -e .`)"
    ) from err

__all__ = ["CDecoder", "RobotReceiver", "ffi", "lib"]


def _packet(c_packet: object) -> RadioPacket:
    wheels = np.array(list(c_packet.wheels), dtype=np.int16).reshape(5, 2)  # type: ignore[attr-defined]
    wheels.flags.writeable = False
    return RadioPacket(seq=int(c_packet.seq), flags=int(c_packet.flags), wheels=wheels)  # type: ignore[attr-defined]


class CDecoder:
    """The firmware's byte-at-a-time decoder behind the host ``Decoder`` interface."""

    def __init__(self) -> None:
        self._state = ffi.new("radio_decoder_t *")
        lib.radio_decoder_init(self._state)
        self.results: list[int] = []  # every non-NONE push result, for tests

    def feed(self, data: bytes) -> list[RadioPacket]:
        packets: list[RadioPacket] = []
        for byte in bytes(data):
            rc = lib.radio_decoder_push(self._state, byte)
            if rc == lib.RADIO_PACKET:
                packets.append(_packet(self._state.last))
            if rc != lib.RADIO_NONE:
                self.results.append(int(rc))
        return packets

    @property
    def packets_ok(self) -> int:
        return int(self._state.packets_ok)

    @property
    def frames_bad(self) -> int:
        return int(self._state.frames_bad)


class RobotReceiver:
    """One robot's receiver: the decoder, its command extraction and the watchdog."""

    def __init__(self, robot_id: int, timeout_ms: int) -> None:
        self._state = ffi.new("radio_robot_t *")
        if not (0 <= robot_id <= 255 and 0 <= timeout_ms <= 0xFFFFFFFF):
            raise ValueError(f"robot_id {robot_id} / timeout_ms {timeout_ms} out of range")
        rc = lib.radio_robot_init(self._state, robot_id, timeout_ms)
        if rc != 0:
            raise ValueError(
                f"radio_robot_init refused robot_id={robot_id}, timeout_ms={timeout_ms} ({rc})"
            )

    def receive(self, data: bytes) -> int:
        """Feed bytes as the UART would; returns how many valid packets arrived."""
        count = 0
        for byte in bytes(data):
            if lib.radio_robot_rx_byte(self._state, byte) == lib.RADIO_PACKET:
                count += 1
        return count

    def tick(self, elapsed_ms: int) -> None:
        lib.radio_robot_tick(self._state, elapsed_ms)

    @property
    def motors(self) -> tuple[int, int]:
        return (int(self._state.left), int(self._state.right))

    @property
    def timed_out(self) -> bool:
        return bool(self._state.timed_out)
