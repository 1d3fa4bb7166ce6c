"""The per-frame telemetry decoded fast: an unsigned MAVLink 2 frame of one of a few message
types (the streams every frame brings) turned into the very message object pymavlink's
``MAVLink.decode`` builds (same class, fields, header, buffer and CRC), without pymavlink's
byte-by-byte parser around it, which costs more than the decoding itself.

Anything else is left to pymavlink (``decode`` returns None): a signed frame, a frame whose
length, flags or CRC is not right (pymavlink then reports it as bad data, as before), a type
not in the table. pymavlink-free: ``companion.link`` hands in the message classes and the
header class; ``tests/companion/test_frame_decoder.py`` compares the objects with pymavlink's.
"""

from __future__ import annotations

from typing import Any

from .internals_wire import crc_x25

MAGIC_V2 = 0xFD
HEADER_LEN = 10
CRC_LEN = 2


class FrameDecoder:
    """Decodes the unsigned MAVLink 2 frames of the message classes given (scalar fields
    only: a class with an array or a string field is refused)."""

    def __init__(self, classes: list[type], header: type) -> None:
        self._header = header
        self._table: dict[int, tuple] = {}
        for cls in classes:
            if sum(cls.lengths) != len(cls.lengths):
                raise ValueError(f"{cls.msgname} has array or string fields")
            self._table[cls.id] = (cls, bytes((cls.crc_extra,)), cls.unpacker,
                                   tuple(cls.orders), cls.unpacker.size)

    def decode(self, data: bytes, start: int = 0) -> tuple[Any, int] | None:
        """(message, end) of the frame at ``data[start:]``, or None to leave it to pymavlink."""
        n = len(data) - start
        if n < HEADER_LEN + CRC_LEN or data[start] != MAGIC_V2 or data[start + 2] != 0:
            return None
        end = start + HEADER_LEN + data[start + 1] + CRC_LEN
        if end > len(data):
            return None
        msgid = data[start + 7] | data[start + 8] << 8 | data[start + 9] << 16
        entry = self._table.get(msgid)
        if entry is None:
            return None
        cls, crc_extra, unpacker, orders, size = entry
        frame = data[start:end]
        crc = frame[-2] | frame[-1] << 8
        if crc_x25(frame[1:-CRC_LEN] + crc_extra) != crc:
            return None
        payload = frame[HEADER_LEN:-CRC_LEN]
        if len(payload) < size:
            payload += bytes(size - len(payload))
        t = unpacker.unpack(payload[:size])
        msg = cls(*[t[i] for i in orders])
        buf = bytearray(frame)
        msg._msgbuf = buf
        msg._payload = buf[6:-CRC_LEN]  # as pymavlink slices it
        msg._crc = crc
        msg._header = self._header(msgid, 0, frame[3], frame[1], frame[4], frame[5], frame[6])
        return msg, end
