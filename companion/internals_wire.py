"""The laws' internals as MAVLink 2 frames, encoded without pymavlink: NAMED_VALUE_FLOAT and
DEBUG_FLOAT_ARRAY byte for byte as pymavlink's encoder writes them (unsigned, trailing zero
bytes of the payload cut as MAVLink 2 does, X.25 CRC with the message's CRC_EXTRA), at a
fraction of its cost: a frame publishes some 25 of them, and pymavlink builds a message object
for each. ``tests/companion/test_internals_wire.py`` compares the bytes with pymavlink's over
many values, names, lengths and sequence numbers.

The frames are numbered by this encoder's own sequence (the internals go to the tlog and a
monitor only, never to the vehicle, so the vehicle's link sees no gaps in its sequence)."""

from __future__ import annotations

import struct
from binascii import crc_hqx
from collections.abc import Sequence

try:  # pymavlink's own CRC (a dependency of pymavlink); the same CRC in the stdlib below
    from fastcrc.crc16 import mcrf4xx as _fast_crc
except ImportError:  # pragma: no cover - pymavlink installs fastcrc
    _fast_crc = None

NAMED_VALUE_FLOAT = (251, 170)
"""Message id and CRC_EXTRA (common.xml; checked against pymavlink in the tests)."""
DEBUG_FLOAT_ARRAY = (350, 232)
DEBUG_FLOAT_ARRAY_LEN = 58
"""Floats a DEBUG_FLOAT_ARRAY carries."""
NAME_LEN = 10

_REVERSED = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))
_HEADER = struct.Struct("<BBBBBBHB")
_NVF = struct.Struct("<If10s")
_MSGID = struct.Struct("<HB")
_DFA_HEAD = "<QH10s"


def crc_x25_stdlib(data: bytes) -> int:
    """CRC-16/MCRF4XX (MAVLink's X.25) from the stdlib: the reflected CRC is the bit-reversed
    CCITT CRC (``binascii.crc_hqx``) of the bit-reversed bytes."""
    c = crc_hqx(data.translate(_REVERSED), 0xFFFF)
    return _REVERSED[c & 0xFF] << 8 | _REVERSED[c >> 8]


crc_x25 = _fast_crc or crc_x25_stdlib
"""CRC-16/MCRF4XX of bytes (initial 0xFFFF)."""


class InternalsWire:
    """Encodes the internals' frames of one source (sysid, compid) with its own sequence."""

    def __init__(self, sysid: int, compid: int) -> None:
        self.sysid, self.compid = sysid, compid
        self.seq = 0
        self._dfa: dict[int, struct.Struct] = {}
        self._nvf_whole: dict[bytes, tuple[struct.Struct, bytes] | None] = {}
        msgid, self._nvf_extra = NAMED_VALUE_FLOAT[0], bytes((NAMED_VALUE_FLOAT[1],))
        self._nvf_ids = bytes((sysid, compid)) + _MSGID.pack(msgid & 0xFFFF, msgid >> 16)

    def _frame(self, msgid: int, crc_extra: int, payload: bytes) -> bytes:
        payload = payload.rstrip(b"\x00") or payload[:1]
        body = _HEADER.pack(len(payload), 0, 0, self.seq, self.sysid, self.compid,
                            msgid & 0xFFFF, msgid >> 16) + payload
        self.seq = (self.seq + 1) & 0xFF
        crc = crc_x25(body + bytes((crc_extra,)))
        return b"\xfd" + body + bytes((crc & 0xFF, crc >> 8))

    def named_value_float(self, time_boot_ms: int, name: bytes, value: float) -> bytes:
        """One NAMED_VALUE_FLOAT frame (``name``: at most 10 bytes)."""
        return self.named_value_floats(time_boot_ms, ((name, value),))[0]

    def named_value_floats(self, time_boot_ms: int,
                           named: Sequence[tuple[bytes, float]]) -> list[bytes]:
        """A NAMED_VALUE_FLOAT frame of each (name, value), numbered in order, in one loop (a
        frame sends some 30): for a name that ends the payload, the frame but its CRC in one
        ``struct`` call (``_whole_frame``); else ``_frame``'s way."""
        pack, crc, ids, extra = _NVF.pack, crc_x25, self._nvf_ids, self._nvf_extra
        wholes = self._nvf_whole
        seq = self.seq
        frames = []
        for name, value in named:
            whole = wholes.get(name, False)
            if whole is False:
                whole = wholes[name] = self._whole_frame(name)
            if whole is None:
                payload = pack(time_boot_ms, value, name).rstrip(b"\x00") or b"\x00"
                head = b"\xfd" + bytes((len(payload), 0, 0, seq)) + ids + payload
            else:
                head = whole[0].pack(whole[1], seq, ids, time_boot_ms, value, name)
            seq = (seq + 1) & 0xFF
            frames.append(head + crc(head[1:] + extra).to_bytes(2, "little"))
        self.seq = seq
        return frames

    @staticmethod
    def _whole_frame(name: bytes) -> tuple[struct.Struct, bytes] | None:
        """For a name of 1-10 bytes whose last is not zero (the payload's trailing zeros are
        then the name's padding only, so its length is fixed): the struct of the frame but its
        CRC and the frame's first 4 bytes; None for any other name."""
        if not 0 < len(name) <= NAME_LEN or name[-1] == 0:
            return None
        return (struct.Struct(f"<4sB5sIf{len(name)}s"),
                bytes((0xFD, _NVF.size - NAME_LEN + len(name), 0, 0)))

    def debug_float_array(self, time_usec: int, name: bytes, array_id: int,
                          data: Sequence[float]) -> bytes:
        """One DEBUG_FLOAT_ARRAY frame of the first 58 floats of ``data`` (zeros after)."""
        n = min(len(data), DEBUG_FLOAT_ARRAY_LEN)
        packer = self._dfa.get(n)
        if packer is None:
            packer = self._dfa[n] = struct.Struct(f"{_DFA_HEAD}{n}f")
        return self._frame(*DEBUG_FLOAT_ARRAY,
                           packer.pack(time_usec, array_id, name, *data[:n]))
