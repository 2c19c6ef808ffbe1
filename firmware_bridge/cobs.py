"""Consistent Overhead Byte Stuffing (Cheshire & Baker 1999).

Written here rather than taken from the PyPI ``cobs`` package: the firmware needs
the same algorithm in C anyway (``firmware/radio_decoder.c``), the two are held
to the same test vectors, and 40 lines do not justify a run-time dependency on
the match computer.

An encoded block never contains a zero byte, so a zero can delimit frames and a
receiver resynchronises at the next zero after noise.
"""

from __future__ import annotations


class CobsDecodeError(ValueError):
    """The bytes are not a valid COBS encoding."""


def cobs_encode(data: bytes) -> bytes:
    """Encode ``data``: the result has no zero byte and is len(data) + 1 + len(data)//254 long."""
    out = bytearray()
    block = bytearray()
    for byte in data:
        if byte == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
        else:
            block.append(byte)
            if len(block) == 254:
                out.append(255)
                out += block
                block.clear()
    out.append(len(block) + 1)
    out += block
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """Decode one COBS block (without its zero delimiter); raise CobsDecodeError if invalid."""
    out = bytearray()
    i = 0
    n = len(data)
    if n == 0:
        raise CobsDecodeError("empty COBS block")
    while i < n:
        code = data[i]
        if code == 0:
            raise CobsDecodeError(f"zero byte inside COBS block at offset {i}")
        end = i + code
        if end > n:
            raise CobsDecodeError(f"COBS code {code} at offset {i} runs past the block end")
        chunk = data[i + 1 : end]
        if 0 in chunk:
            raise CobsDecodeError("zero byte inside COBS block")
        out += chunk
        i = end
        # A code below 255 stands for a zero after its run, except at the very end.
        if code < 255 and i < n:
            out.append(0)
    return bytes(out)
