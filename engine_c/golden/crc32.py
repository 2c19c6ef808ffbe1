"""Golden model of csrc/crc32.c: CRC-32/ISO-HDLC (zlib's), computed bit by bit."""

from __future__ import annotations

POLY = 0xEDB88320
CHECK = 0xCBF43926  # CRC of b"123456789"


def _crc_table() -> list[int]:
    table = []
    for n in range(256):
        c = n
        for _ in range(8):
            c = (c >> 1) ^ POLY if c & 1 else c >> 1
        table.append(c)
    return table


CRC_TABLE = _crc_table()


def mirosot_crc32_update(crc: int, data: bytes) -> int:
    c = crc ^ 0xFFFFFFFF
    for byte in data:
        c = CRC_TABLE[(c ^ byte) & 0xFF] ^ (c >> 8)
    return c ^ 0xFFFFFFFF


def mirosot_crc32(data: bytes) -> int:
    return mirosot_crc32_update(0, data)
