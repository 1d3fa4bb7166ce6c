"""MAVLink 2 frames packed and unpacked without pymavlink: the telemetry the vehicle sends every
frame, the overrides it receives.

The bytes are those of pymavlink's ``MAVLink_message.pack`` (``tests/plant_bridge/
test_mavlink2_frames.py`` compares them on random messages of every type this packs, signed and
unsigned): the payload in wire order with its trailing zero bytes cut, one byte kept (MAVLink 2
payload truncation); the 10-byte header (0xFD, length, incompat flags, compat flags 0, sequence,
system, component, 24-bit message id); the CRC-16/MCRF4XX (MAVLink's X.25 CRC) of everything
after 0xFD and the message's CRC_EXTRA; when signing, the link id, the 48-bit timestamp
(incremented per frame) and the first 6 bytes of SHA-256(secret key + frame).

A ``Layout`` is one message's wire form; ``plant_bridge.mavlink_wire`` (the vehicle's only
pymavlink module) builds it from pymavlink's dialect, CRC_EXTRA included. A string field
(``char[n]``) is one bytes value, zero-padded or cut to n as pymavlink's struct does; messages
with numeric array fields are not packed here: pymavlink packs them.

``unpack`` decodes only the plainest case, one whole unsigned frame of a known message whose
CRC is good and whose payload is not longer than the message's, as pymavlink decodes it (the
payload zero-extended, strings cut at their first trailing zero); anything else is left to
pymavlink, which decodes or refuses it and counts why.
"""

from __future__ import annotations

import binascii
import hashlib
import struct
from collections.abc import Callable
from dataclasses import dataclass
from operator import itemgetter
from typing import Protocol

STX_V2 = 0xFD
IFLAG_SIGNED = 0x01
_HEADER = struct.Struct("<BBBBBBBHB")
_CRC = struct.Struct("<H")
_SIGNATURE_HEAD = struct.Struct("<BQ")
_MIRROR = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))
"""Each byte with its bits in reverse order."""


def x25_crc(data: bytes) -> int:
    """CRC-16/MCRF4XX of ``data`` (polynomial 0x1021 reflected, initial 0xFFFF, no final xor):
    the standard library's table-driven CRC-CCITT (``binascii.crc_hqx``, not reflected) of the
    bit-mirrored bytes, mirrored back, which is the same CRC with reflected input and output."""
    c = binascii.crc_hqx(data.translate(_MIRROR), 0xFFFF)
    return _MIRROR[c & 0xFF] << 8 | _MIRROR[c >> 8]


class Signing(Protocol):
    """The signing state of a link (pymavlink's ``MAVLinkSigning`` has these attributes)."""

    secret_key: bytes
    link_id: int
    timestamp: int


@dataclass(frozen=True)
class Layout:
    """One message's wire form: its arguments (the encoder's order) to payload bytes."""

    msgid: int
    crc_extra: int
    wire: struct.Struct
    """The payload's struct, fields in wire order (by size, extensions last)."""
    n_args: int
    to_wire: Callable[[tuple], tuple] | None
    """The arguments in wire order (None: they are in it)."""
    to_args: Callable[[tuple], tuple] | None
    """The wire fields in argument order (None: they are in it)."""
    strings: tuple[int, ...]
    """The arguments that are strings."""
    defaults: tuple[int | float, ...]
    """The values of the trailing arguments that may be left out (extension fields)."""

    def complete(self, fields: tuple) -> tuple:
        """``fields`` with the left-out trailing arguments at their defaults (TypeError for a
        wrong count)."""
        missing = self.n_args - len(fields)
        if not 0 < missing <= len(self.defaults):
            raise TypeError(f"message {self.msgid}: {len(fields)} fields, expected "
                            f"{self.n_args - len(self.defaults)}..{self.n_args}")
        return (*fields, *self.defaults[len(self.defaults) - missing:])


def layout(msgid: int, crc_extra: int, wire_format: str, arg_names: list[str],
           wire_names: list[str], defaults: tuple[int | float, ...]) -> Layout:
    """The ``Layout`` of a message whose arguments ``arg_names`` go on the wire in the order
    ``wire_names`` with the struct format ``wire_format`` (one value per field)."""
    if sorted(arg_names) != sorted(wire_names) or struct.calcsize(wire_format) == 0:
        raise ValueError(f"message {msgid}: argument and wire fields differ")
    wire = struct.Struct(wire_format)
    if len(wire.unpack(bytes(wire.size))) != len(wire_names):
        raise ValueError(f"message {msgid}: {wire_format!r} is not one value per field")
    order = [arg_names.index(n) for n in wire_names]
    inverse = [wire_names.index(n) for n in arg_names]
    identity = order == sorted(order)
    wire_strings = {wire_names[i] for i, v in enumerate(wire.unpack(bytes(wire.size)))
                    if isinstance(v, bytes)}
    return Layout(msgid, crc_extra, wire, len(order), None if identity else itemgetter(*order),
                  None if identity else itemgetter(*inverse),
                  tuple(i for i, n in enumerate(arg_names) if n in wire_strings), tuple(defaults))


def pack(lay: Layout, fields: tuple, seq: int, sysid: int, compid: int,
         signing: Signing | None = None) -> bytes:
    """The MAVLink 2 frame of ``fields`` (all the arguments, or all but trailing defaults):
    signed, and ``signing.timestamp`` advanced, when ``signing`` is given. TypeError for a
    wrong count, struct.error for a value its field cannot hold."""
    if len(fields) != lay.n_args:
        fields = lay.complete(fields)
    payload = (lay.wire.pack(*fields) if lay.to_wire is None
               else lay.wire.pack(*lay.to_wire(fields))).rstrip(b"\0") or b"\0"
    msgid = lay.msgid
    frame = _HEADER.pack(STX_V2, len(payload), IFLAG_SIGNED if signing is not None else 0, 0,
                         seq, sysid, compid, msgid & 0xFFFF, msgid >> 16) + payload
    frame += _CRC.pack(x25_crc(frame[1:] + bytes((lay.crc_extra,))))
    if signing is None:
        return frame
    frame += _SIGNATURE_HEAD.pack(signing.link_id, signing.timestamp)[:7]
    frame += hashlib.sha256(signing.secret_key + frame).digest()[:6]
    signing.timestamp += 1
    return frame


@dataclass(frozen=True)
class Unpacked:
    """One frame ``unpack`` decoded: its header and its fields (the encoder's arguments)."""

    seq: int
    sysid: int
    compid: int
    compat_flags: int
    length: int
    """The payload's length on the wire."""
    crc: int
    fields: tuple


def unpack(lay: Layout, frame: bytes) -> Unpacked | None:
    """``frame`` decoded if it is one whole unsigned MAVLink 2 frame of message ``lay.msgid``
    with a good CRC and a payload no longer than the message's; else None."""
    n = len(frame)
    if n < 12 or frame[0] != STX_V2 or frame[2] != 0 or n != frame[1] + 12:
        return None
    _, length, _, compat, seq, sysid, compid, low, high = _HEADER.unpack_from(frame)
    if low | high << 16 != lay.msgid or length > lay.wire.size:
        return None
    crc = _CRC.unpack_from(frame, n - 2)[0]
    if crc != x25_crc(frame[1:n - 2] + bytes((lay.crc_extra,))):
        return None
    fields = lay.wire.unpack(frame[10:n - 2] + bytes(lay.wire.size - length))
    if lay.to_args is not None:
        fields = lay.to_args(fields)
    if lay.strings:
        fields = list(fields)
        for i in lay.strings:
            fields[i] = fields[i].rstrip(b"\0")
        fields = tuple(fields)
    return Unpacked(seq, sysid, compid, compat, length, crc, fields)
