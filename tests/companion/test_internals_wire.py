"""The internals' hand-written encoder writes exactly pymavlink's bytes."""

import math
import os
import random
import struct

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from companion.internals_wire import (  # noqa: E402
    DEBUG_FLOAT_ARRAY,
    NAMED_VALUE_FLOAT,
    InternalsWire,
    crc_x25,
    crc_x25_stdlib,
)


def _reference(sysid: int, compid: int, seq: int) -> mavlink.MAVLink:
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    return mav


def _values(rng: random.Random) -> list[float]:
    special = [0.0, -0.0, 1.0, -1.0, 1e-45, 3.4e38, -3.4e38, math.inf, -math.inf, math.nan,
               1e-300, 123456.789]
    return special + [rng.uniform(-1e4, 1e4) for _ in range(300)] + \
        [rng.gauss(0.0, 1e-3) for _ in range(100)]


def test_ids_and_crc_extra_are_pymavlinks():
    assert NAMED_VALUE_FLOAT == (mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
                                 mavlink.MAVLink_named_value_float_message.crc_extra)
    assert DEBUG_FLOAT_ARRAY == (mavlink.MAVLINK_MSG_ID_DEBUG_FLOAT_ARRAY,
                                 mavlink.MAVLink_debug_float_array_message.crc_extra)


def test_stdlib_crc_is_the_x25_crc():
    rng = random.Random(3)
    for n in [0, 1, 2, 9, 33, 255, 300]:
        data = bytes(rng.randrange(256) for _ in range(n))
        assert crc_x25_stdlib(data) == mavlink.x25crc(data).crc == crc_x25(data)
    assert crc_x25_stdlib(b"123456789") == 0x6F91  # CRC-16/MCRF4XX check value


def test_named_value_float_bytes_equal_pymavlinks():
    rng = random.Random(1)
    names = [b"x", b"engaged", b"lat_phi_r", b"lon_dth_a", b"0123456789", b"\x00a"]
    wire = InternalsWire(255, 191)
    checked = 0
    for value in _values(rng):
        for name in names:
            t_ms = rng.choice([0, 1, 20, 2**32 - 1, rng.randrange(2**32)])
            ref = _reference(255, 191, wire.seq)
            expected = mavlink.MAVLink_named_value_float_message(t_ms, name, value).pack(ref)
            assert wire.named_value_float(t_ms, name, value) == expected, (t_ms, name, value)
            checked += 1
    assert checked > 2000 and wire.seq == checked % 256


def test_a_frames_named_values_in_one_call_are_pymavlinks_in_sequence():
    rng = random.Random(2)
    wire = InternalsWire(255, 191)
    wire.seq = 250  # the sequence wraps within the batch
    names = [b"lat_e_phi", b"dly_link", b"x", b"ab\x00", b"", b"0123456789", b"01234567890"]
    named = [(rng.choice(names), v) for v in _values(rng)][:80]
    ref = _reference(255, 191, 250)
    expected = []
    for name, value in named:
        expected.append(mavlink.MAVLink_named_value_float_message(7, name, value).pack(ref))
        ref.seq = (ref.seq + 1) % 256
    assert wire.named_value_floats(7, named) == expected
    assert wire.seq == (250 + len(named)) % 256 and wire.named_value_floats(7, []) == []


def test_an_all_zero_payload_keeps_one_byte_as_pymavlink():
    wire = InternalsWire(1, 1)
    expected = mavlink.MAVLink_named_value_float_message(0, b"", 0.0).pack(_reference(1, 1, 0))
    assert wire.named_value_float(0, b"", 0.0) == expected
    assert expected[1] == 1  # payload length


@pytest.mark.parametrize("sysid,compid", [(255, 191), (1, 1), (42, 250)])
def test_debug_float_array_bytes_equal_pymavlinks(sysid, compid):
    rng = random.Random(sysid)
    wire = InternalsWire(sysid, compid)
    pool = _values(rng)
    for n in [0, 1, 2, 23, 57, 58, 60]:
        for trial in range(30):
            data = [rng.choice(pool) for _ in range(n)]
            if trial % 5 == 0 and n:
                data[-1] = 0.0  # trailing zeros of the data are cut too
            t_us = rng.randrange(2**64)
            array_id = rng.randrange(2**16)
            ref = _reference(sysid, compid, wire.seq)
            padded = (data + [0.0] * 58)[:58]
            expected = mavlink.MAVLink_debug_float_array_message(
                t_us, b"lat_W", array_id, padded).pack(ref)
            assert wire.debug_float_array(t_us, b"lat_W", array_id, data) == expected


def test_a_value_pymavlink_cannot_pack_is_refused_alike():
    with pytest.raises(struct.error):
        mavlink.MAVLink_named_value_float_message(-1, b"x", 1.0).pack(_reference(1, 1, 0))
    with pytest.raises(struct.error):
        InternalsWire(1, 1).named_value_float(-1, b"x", 1.0)
    with pytest.raises(OverflowError):
        InternalsWire(1, 1).named_value_float(0, b"x", 1e39)


def test_frames_decode_with_pymavlink():
    wire = InternalsWire(255, 191)
    mav = mavlink.MAVLink(None)
    msg = mav.decode(bytearray(wire.named_value_float(1234, b"loop_us", 812.5)))
    assert (msg.get_type(), msg.time_boot_ms, msg.name, msg.value) == (
        "NAMED_VALUE_FLOAT", 1234, "loop_us", 812.5)
    msg = mav.decode(bytearray(wire.debug_float_array(5, b"lat_W", 1, [0.5, 2.0])))
    assert (msg.name, msg.array_id, list(msg.data[:3])) == ("lat_W", 1, [0.5, 2.0, 0.0])
