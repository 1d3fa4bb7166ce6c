"""The tlog reader's own NAMED_VALUE_FLOAT decoder (``mission.fly.tlog.named_value_float``)
gives what pymavlink decodes, and leaves to pymavlink what it cannot vouch for."""

from __future__ import annotations

import math
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega  # noqa: E402

from companion.internals_wire import InternalsWire  # noqa: E402
from mission.fly.tlog import named_value_float  # noqa: E402

VALUES = [0.0, -0.0, 1.0, -1.5e-7, 3.4e38, 12345.678, math.inf, 1e-45]
NAMES = [b"engaged", b"lat_phi_r", b"loop_us", b"a", b"ten_chars_"]


@pytest.mark.parametrize("t_ms", [0, 1, 20, 65536, 2**32 - 1])
def test_every_value_name_and_time_decodes_as_pymavlink_decodes_it(t_ms):
    wire = InternalsWire(255, 191)
    mav = ardupilotmega.MAVLink(None)
    for name in NAMES:
        for value in VALUES:
            frame = wire.named_value_float(t_ms, name, value)
            ours = named_value_float(frame, 0, len(frame))
            theirs = mav.decode(bytearray(frame))
            assert ours is not None
            assert (ours.get_type(), ours.get_srcSystem(), ours.time_boot_ms, ours.name) == (
                theirs.get_type(), theirs.get_srcSystem(), theirs.time_boot_ms, theirs.name)
            assert ours.value == theirs.value or (math.isnan(ours.value)
                                                  and math.isnan(theirs.value))


def test_a_bad_crc_a_signed_frame_or_another_message_is_left_to_pymavlink():
    frame = bytearray(InternalsWire(255, 191).named_value_float(20, b"engaged", 1.0))
    assert named_value_float(bytes(frame), 0, len(frame)) is not None
    bad = frame.copy()
    bad[12] ^= 0x01  # a payload bit flipped: the CRC fails
    assert named_value_float(bytes(bad), 0, len(bad)) is None
    signed = frame.copy()
    signed[2] |= 1  # incompat flag "signed": not this decoder's
    assert named_value_float(bytes(signed), 0, len(signed)) is None
    mav = ardupilotmega.MAVLink(None, srcSystem=1, srcComponent=1)
    hb = mav.heartbeat_encode(1, 3, 0, 0, 4).pack(mav)
    assert named_value_float(hb, 0, len(hb)) is None
