"""The companion's per-frame commands packed fast: an unsigned MAVLink 2 frame of a message with
scalar fields only (RC_CHANNELS_OVERRIDE, sent every frame) byte for byte as pymavlink's
``MAVLink_message.pack`` writes it, without building pymavlink's message object and header
around it, which cost more than the packing itself.

The bytes: the payload in wire order with its trailing zero bytes cut, one byte kept (MAVLink 2
payload truncation); the 10-byte header (0xFD, length, incompat flags 0, compat flags 0,
sequence, system, component, 24-bit message id); the X.25 CRC of everything after 0xFD and the
message's CRC_EXTRA. A signed link is left to pymavlink (``companion.link``).
pymavlink-free: ``companion.link`` hands in the message class;
``tests/companion/test_frame_encoder.py`` compares the bytes with pymavlink's.
"""

from __future__ import annotations

import struct
from operator import itemgetter

from .internals_wire import crc_x25

MAGIC_V2 = 0xFD
_HEADER = struct.Struct("<BBBBBBBHB")


class FrameEncoder:
    """Packs unsigned MAVLink 2 frames of one message class (scalar fields only: a class with
    an array or a string field is refused)."""

    def __init__(self, cls: type) -> None:
        if sum(cls.lengths) != len(cls.lengths) or "s" in cls.unpacker.format:
            raise ValueError(f"{cls.msgname} has array or string fields")
        self.msgid = cls.id
        self._wire = cls.unpacker
        self._crc_extra = bytes((cls.crc_extra,))
        # the encoder's arguments (``fieldnames``) into wire order: argument k is wire field
        # orders[k]
        to_wire = [0] * len(cls.orders)
        for k, j in enumerate(cls.orders):
            to_wire[j] = k
        self._to_wire = None if to_wire == sorted(to_wire) else itemgetter(*to_wire)

    def frame(self, args: tuple, seq: int, sysid: int, compid: int) -> bytes:
        """The frame of ``args`` (every field, in the order of pymavlink's ``*_encode``).
        struct.error for a value its field cannot hold, as pymavlink."""
        wire = args if self._to_wire is None else self._to_wire(args)
        payload = self._wire.pack(*wire).rstrip(b"\x00") or b"\x00"
        msgid = self.msgid
        body = _HEADER.pack(MAGIC_V2, len(payload), 0, 0, seq, sysid, compid,
                            msgid & 0xFFFF, msgid >> 16) + payload
        return body + crc_x25(body[1:] + self._crc_extra).to_bytes(2, "little")
