"""Checksums, each named by its entry in the CRC catalogue (reveng).

* CRC-16/CCITT-FALSE (also catalogued as CRC-16/IBM-3740): width 16, poly 0x1021,
  init 0xFFFF, not reflected, xorout 0x0000, check("123456789") = 0x29B1.
  Used by the radio packets; ``firmware/radio_decoder.c`` computes the same.
* CRC-32/ISO-HDLC (zlib's ``crc32``): check("123456789") = 0xCBF43926.
  Used by the match log.
"""

from __future__ import annotations

import zlib

CRC16_CCITT_FALSE_POLY = 0x1021
CRC16_CCITT_FALSE_INIT = 0xFFFF


def _make_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ CRC16_CCITT_FALSE_POLY) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
        table.append(crc)
    return tuple(table)


_TABLE = _make_table()


def crc16_ccitt_false(data: bytes, crc: int = CRC16_CCITT_FALSE_INIT) -> int:
    """CRC-16/CCITT-FALSE of ``data``; pass a previous result as ``crc`` to continue."""
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ _TABLE[((crc >> 8) ^ byte) & 0xFF]
    return crc


def crc32_iso_hdlc(data: bytes) -> int:
    """CRC-32/ISO-HDLC (the zlib / Ethernet CRC-32) of ``data``."""
    return zlib.crc32(data) & 0xFFFFFFFF
