"""The vehicle's own MAVLink 2 packer and unpacker against pymavlink: the same bytes for random
messages of every type without numeric array fields (truncation edge cases, strings short, full
and too long, extension fields left out, signed and unsigned), the same CRC, one sequence number
shared by both on a link; the same messages decoded, and every frame it does not decode
(signed, cut, joined, bad CRC, too long) left to pymavlink with the same outcome."""

from __future__ import annotations

import random
import struct

from plant_bridge.link_counters import Counters
from plant_bridge.mavlink2_frames import pack, unpack, x25_crc
from plant_bridge.mavlink_wire import mavlink, open_link, wire_layout
from plant_bridge.telemetry import ENCODERS

M = mavlink
INT_RANGES = {"int8_t": (-128, 127), "uint8_t": (0, 255), "int16_t": (-2**15, 2**15 - 1),
              "uint16_t": (0, 2**16 - 1), "int32_t": (-2**31, 2**31 - 1),
              "uint32_t": (0, 2**32 - 1), "int64_t": (-2**63, 2**63 - 1),
              "uint64_t": (0, 2**64 - 1)}


def _lengths(cls: type) -> list[int]:
    """The array length of each argument (pymavlink lists them in wire order)."""
    by_name = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
    return [by_name[name] for name in cls.fieldnames]


PACKED = [i for i, c in sorted(M.mavlink_map.items())
          if all(t == "char" for n, t in zip(_lengths(c), c.fieldtypes, strict=True) if n)]


def _value(rng: random.Random, ftype: str, length: int) -> int | float | bytes:
    """A field value biased to the cases truncation cares about: zero, extremes, -0.0, a
    string ending in zeros or longer than its field."""
    if length:
        n = rng.choice((0, 1, length - 1, length, length + 3))
        return rng.choice((b"", b"A" * n, rng.randbytes(n), b"T_BETA\0\0"))
    if ftype in INT_RANGES:
        lo, hi = INT_RANGES[ftype]
        return rng.choice((0, 0, lo, hi, 1, 256 if hi > 256 else 1, rng.randint(lo, hi)))
    return rng.choice((0.0, 0.0, -0.0, 1.0, float("nan"), float("inf"), 1e-45,
                       rng.uniform(-1e6, 1e6), rng.uniform(-1.0, 1.0)))


def _fields(rng: random.Random, cls: type, mode: str) -> list:
    """Random arguments of ``cls``: ``random``, all zero, or zero from a random field on."""
    lengths = _lengths(cls)
    values = [_value(rng, t, n) for t, n in zip(cls.fieldtypes, lengths, strict=True)]
    zeros = [b"" if n else 0 for n in lengths]
    if mode == "zero":
        values = zeros
    elif mode == "zero_tail":
        cut = rng.randrange(len(values))
        values[cut:] = zeros[cut:]
    return values


def _codec(sysid: int = 1, compid: int = 1) -> object:
    return M.MAVLink(None, srcSystem=sysid, srcComponent=compid)


def test_x25_crc_is_pymavlinks_on_every_length():
    rng = random.Random(1)
    for n in range(0, 300):
        data = rng.randbytes(n)
        assert x25_crc(data) == M.x25crc(data).crc, n
    assert x25_crc(b"123456789") == 0x6F91  # CRC-16/MCRF4XX check value


def test_every_message_without_arrays_packs_to_pymavlinks_bytes():
    rng = random.Random(2)
    assert {M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
            M.MAVLINK_MSG_ID_STATUSTEXT} <= set(PACKED) and len(PACKED) > 200
    lengths = set()
    for msgid in PACKED:
        cls, lay = M.mavlink_map[msgid], wire_layout(msgid)
        assert lay.crc_extra == cls.crc_extra and lay.wire.size == cls.unpacker.size
        assert lay.n_args == len(cls.fieldnames)
        for k in range(12):
            fields = _fields(rng, cls, ("random", "zero", "zero_tail")[k % 3])
            mav = _codec(rng.randint(1, 255), rng.randint(0, 255))
            mav.seq = rng.randint(0, 255)
            expected = cls(*fields).pack(mav)
            got = pack(lay, tuple(fields), mav.seq, mav.srcSystem, mav.srcComponent)
            assert got == expected, (cls.msgname, fields)
            lengths.add(got[1])
    assert 1 in lengths  # an all-zero payload keeps one byte, as MAVLink 2 does


def test_truncation_edge_cases():
    att = M.MAVLINK_MSG_ID_ATTITUDE
    cases = [(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),         # all zero: one byte kept
             (0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.0),        # -0.0 last: its 0x80 byte stays
             (1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),         # only the first byte non-zero
             (0, 0.0, 0.0, 0.0, 0.0, 0.0, 1e-45),       # the last field's first byte only
             (2**32 - 1, 1.0, -1.0, 3.0, 0.5, 0.25, 2.0)]  # nothing to cut
    for fields in cases:
        mav = _codec()
        expected = M.MAVLink_attitude_message(*fields).pack(mav)
        assert pack(wire_layout(att), fields, 0, 1, 1) == expected, fields
    assert [len(pack(wire_layout(att), f, 0, 1, 1)) - 12 for f in cases] == [1, 28, 1, 25, 28]


def test_extension_fields_left_out_take_pymavlinks_defaults():
    lay = wire_layout(M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW)
    base = (123456, 0, 1100, 1500, 1900, 1500, 0, 0, 0, 0)
    for n_ext in range(0, 9):
        fields = base + tuple(range(1000, 1000 + n_ext))
        expected = M.MAVLink_servo_output_raw_message(*fields).pack(_codec())
        assert pack(lay, fields, 0, 1, 1) == expected
    for bad in (base[:-1], base + tuple(range(9))):
        try:
            pack(lay, bad, 0, 1, 1)
        except TypeError as e:
            assert "10..18" in str(e)
        else:
            raise AssertionError(f"{len(bad)} fields packed")


def test_signed_frames_are_pymavlinks_and_advance_the_same_timestamp():
    rng = random.Random(3)
    key = bytes(range(32))
    ours, theirs = _codec(7, 1), _codec(7, 1)
    for mav in (ours, theirs):
        mav.signing.secret_key = key
        mav.signing.link_id = 2
        mav.signing.sign_outgoing = True
        mav.signing.timestamp = 123_456_789_012
    for msgid in PACKED[::5]:
        cls = M.mavlink_map[msgid]
        fields = _fields(rng, cls, "zero_tail")
        expected = cls(*fields).pack(theirs)
        got = pack(wire_layout(msgid), tuple(fields), 0, 7, 1, ours.signing)
        assert got == expected and got[2] & 1, cls.msgname
        assert ours.signing.timestamp == theirs.signing.timestamp
    theirs.signing.sign_outgoing = False  # and the other end accepts them as genuine
    peer = _codec(9, 1)
    peer.signing.secret_key, peer.signing.sign_outgoing = key, False
    frame = pack(wire_layout(M.MAVLINK_MSG_ID_VFR_HUD), (50.0, 49.0, 90, 60, 1000.0, 0.5), 0,
                 7, 1, ours.signing)
    assert peer.parse_buffer(frame)[0].get_type() == "VFR_HUD"


def test_a_link_shares_one_sequence_between_pymavlink_and_the_packer():
    """The vehicle's telemetry through ``send_fields`` interleaved with pymavlink messages: the
    bytes a pymavlink-only link sends for the same messages, sequence numbers running on."""
    from mission.pipe import pipe_pair

    sent = []
    for fast in (True, False):
        vehicle, other = pipe_pair("seq")
        link = open_link(vehicle, 0, 1, Counters())
        link.mav.seq = 250
        for i in range(12):
            att = (i, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0)
            if fast:
                link.send_fields(M.MAVLINK_MSG_ID_ATTITUDE, att)
            else:
                link.send(M.MAVLink_attitude_message(*att))
            link.send(link.mav.statustext_encode(6, f"text {i}".encode()))
            # a message with an array field goes through pymavlink from send_fields too
            link.send_fields(M.MAVLINK_MSG_ID_HOME_POSITION,
                             (1, 2, 3, 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, i))
        frames = []
        while (data := other.recv()):
            frames.append(data)
        sent.append(frames)
    assert sent[0] == sent[1] and len(sent[0]) == 36
    assert [f[4] for f in sent[0]] == [(250 + i) % 256 for i in range(36)]


def test_the_vehicles_telemetry_is_packed_here():
    """Every stream message the vehicle encodes has no numeric array field but HOME_POSITION
    and AUTOPILOT_VERSION (sent on request only): pymavlink packs those two."""
    by_pymavlink = {M.mavlink_map[i].msgname for i in ENCODERS if wire_layout(i) is None}
    assert by_pymavlink == {"HOME_POSITION", "AUTOPILOT_VERSION"}
    assert struct.calcsize(wire_layout(M.MAVLINK_MSG_ID_ATTITUDE).wire.format) == 28


DECODE_ATTRS = ("_signed", "_link_id", "_msgbuf", "_payload", "_crc", "_header")


def _fields_of(m: object) -> str:
    """The message's fields, strings raw and decoded (repr: NaN fields compare too)."""
    return repr({k: v for k, v in vars(m).items() if k not in DECODE_ATTRS})


def _same_message(ours: object, theirs: object) -> None:
    assert type(ours) is type(theirs) and _fields_of(ours) == _fields_of(theirs)
    for attr in ("_signed", "_msgbuf", "_payload", "_crc"):
        assert getattr(ours, attr) == getattr(theirs, attr), attr
    assert vars(ours._header) == vars(theirs._header)


def test_unpack_decodes_every_message_as_pymavlink():
    rng = random.Random(4)
    for msgid in PACKED:
        cls, lay = M.mavlink_map[msgid], wire_layout(msgid)
        for k in range(6):
            mav = _codec(rng.randint(1, 255), rng.randint(0, 255))
            mav.seq = rng.randint(0, 255)
            frame = cls(*_fields(rng, cls, ("random", "zero", "zero_tail")[k % 3])).pack(mav)
            theirs = _codec().parse_buffer(frame)[0]
            got = unpack(lay, frame)
            assert _fields_of(cls(*got.fields)) == _fields_of(theirs), cls.msgname
            h = theirs._header
            assert (got.seq, got.sysid, got.compid, got.length, got.crc) == (
                h.seq, h.srcSystem, h.srcComponent, h.mlen, theirs._crc)


def _datagrams(rng: random.Random) -> list[bytes]:
    """RC overrides and heartbeats as the companion sends them, and every kind of frame the
    unpacker must leave to pymavlink."""
    gcs = _codec(255, 190)
    override = gcs.rc_channels_override_encode(1, 1, *[rng.randint(0, 65535) for _ in range(18)])
    good = [override.pack(gcs), gcs.heartbeat_encode(6, 8, 0, 0, 4).pack(gcs),
            gcs.rc_channels_override_encode(0, 0, 0, 0, 0, 0, 0, 0, 0, 0).pack(gcs)]
    frame = good[0]
    bad_crc = bytearray(frame)
    bad_crc[12] ^= 0x40
    longer = bytearray(frame[:10]) + frame[10:-2] + bytes(60 - (len(frame) - 12))
    longer[1] = len(longer) - 10
    extra = M.MAVLink_rc_channels_override_message.crc_extra
    longer += struct.pack("<H", x25_crc(bytes(longer[1:]) + bytes((extra,))))
    signer = _codec(255, 190)
    signer.signing.secret_key, signer.signing.sign_outgoing = bytes(32), True
    signed = override.pack(signer)
    return good + [bytes(bad_crc), frame[:-1], frame + b"\x00", frame + good[1], bytes(longer),
                   signed, b"\xfe" + frame[1:], frame[:10]]


def test_the_vehicles_link_parses_as_pymavlink_with_or_without_the_unpacker():
    """Each datagram parsed by the vehicle's link (the unpacker first) and by pymavlink alone:
    the same messages, the same counters, the codec left in the same state."""
    from mission.pipe import pipe_pair

    rng = random.Random(5)
    for data in _datagrams(rng) * 3:
        counters = Counters()
        link = open_link(pipe_pair("parse")[0], 0, 1, counters)
        ours = link.parse(data)
        alone = _codec()
        alone.robust_parsing = True
        theirs = [m for m in alone.parse_buffer(data) or []
                  if m.get_type() != "BAD_DATA" and not m.get_type().startswith("UNKNOWN_")]
        assert len(ours) == len(theirs), data
        for a, b in zip(ours, theirs, strict=True):
            _same_message(a, b)
        assert counters.messages == len(theirs)
        assert (link.mav.total_packets_received, link.mav.total_bytes_received) == (
            alone.total_packets_received, alone.total_bytes_received)
    datagrams = _datagrams(rng)
    decoded = [unpack(wire_layout(d[7]), d) is not None for d in datagrams]
    assert decoded == [True] * 3 + [False] * 8  # the good ones by the unpacker, no other
    assert unpack(wire_layout(M.MAVLINK_MSG_ID_HEARTBEAT), datagrams[0]) is None
