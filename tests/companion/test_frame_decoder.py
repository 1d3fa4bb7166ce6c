"""The fast decoder builds exactly pymavlink's message objects, and leaves every frame it is
not sure of to pymavlink."""

import os
import random

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from companion.frame_decoder import FrameDecoder  # noqa: E402
from companion.link import FAST_DECODED, Link  # noqa: E402
from mission.pipe import pipe_pair  # noqa: E402

CLASSES = {cls.msgname: cls for cls in mavlink.mavlink_map.values()}
_RANGES = {"B": (0, 255), "b": (-128, 127), "H": (0, 65535), "h": (-32768, 32767),
           "I": (0, 2**32 - 1), "i": (-2**31, 2**31 - 1), "Q": (0, 2**64 - 1)}


def _random_message(cls, rng: random.Random, zeros: bool):
    args = []
    for name in cls.fieldnames:
        code = cls.unpacker.format[1 + cls.ordered_fieldnames.index(name)]
        if zeros and rng.random() < 0.5:
            args.append(0)
        elif code in "fd":
            args.append(rng.choice([0.0, -0.0, rng.uniform(-1e3, 1e3), rng.gauss(0, 1e-4)]))
        else:
            args.append(rng.randint(*_RANGES[code]))
    return cls(*args)


def _same(a, b) -> None:
    assert type(a) is type(b)
    assert a.to_dict() == b.to_dict()
    assert (a.get_msgbuf(), a.get_payload(), a.get_crc(), a.get_signed(), a.get_link_id()) == (
        b.get_msgbuf(), b.get_payload(), b.get_crc(), b.get_signed(), b.get_link_id())
    assert vars(a.get_header()) == vars(b.get_header())
    assert {k: v for k, v in vars(a).items() if k != "_header"} == {
        k: v for k, v in vars(b).items() if k != "_header"}  # every attribute
    assert a.get_fieldnames() == b.get_fieldnames()


@pytest.mark.parametrize("name", FAST_DECODED)
def test_the_objects_are_pymavlinks(name):
    rng = random.Random(name)
    fast = FrameDecoder([CLASSES[n] for n in FAST_DECODED], mavlink.MAVLink_header)
    sender = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    reader = mavlink.MAVLink(None)
    for k in range(300):
        sender.seq = k % 256
        sender.srcSystem, sender.srcComponent = rng.randint(1, 255), rng.randint(0, 255)
        frame = _random_message(CLASSES[name], rng, zeros=k % 3 == 0).pack(sender)
        decoded = fast.decode(frame)
        assert decoded is not None and decoded[1] == len(frame)
        _same(decoded[0], reader.decode(bytearray(frame)))
        bigger = bytearray(b"\x00" + frame + b"\x01")
        assert fast.decode(bigger, 1)[1] == len(frame) + 1


def test_what_it_is_not_sure_of_is_left_to_pymavlink():
    fast = FrameDecoder([CLASSES[n] for n in FAST_DECODED], mavlink.MAVLink_header)
    sender = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    frame = bytearray(sender.attitude_encode(1, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0).pack(sender))
    assert fast.decode(bytes(frame)) is not None
    bad_crc = frame.copy()
    bad_crc[-1] ^= 1
    bad_byte = frame.copy()
    bad_byte[12] ^= 0x40
    flagged = frame.copy()
    flagged[2] = 1  # signed
    other = sender.named_value_float_encode(1, b"x", 1.0).pack(sender)
    for data in (bad_crc, bad_byte, flagged, frame[:-1], frame[:5], b"", other,
                 b"\xfe" + bytes(frame[1:])):
        assert fast.decode(bytes(data)) is None
    with pytest.raises(ValueError, match="array"):
        FrameDecoder([CLASSES["DEBUG_FLOAT_ARRAY"]], mavlink.MAVLink_header)


def test_a_datagram_of_several_frames_and_a_cut_one(tmp_path):
    vehicle, end = pipe_pair("dec")
    link = Link("pipe", sysid=255, compid=191, conn=end)
    sender = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    frames = [sender.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING,
                                      mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4).pack(sender),
              sender.attitude_encode(20, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0).pack(sender),
              sender.named_value_float_encode(20, b"x", 1.0).pack(sender),  # pymavlink's
              sender.vfr_hud_encode(50.0, 50.0, 0, 20, 1000.0, 0.0).pack(sender)]
    vehicle.write(b"".join(frames))
    attitude = sender.attitude_encode(40, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0).pack(sender)
    vehicle.write(attitude + attitude[:-3])  # a frame cut short: dropped, counted
    got = link.poll(0.0)
    assert [m.get_type() for m in got] == ["HEARTBEAT", "ATTITUDE", "NAMED_VALUE_FLOAT",
                                           "VFR_HUD", "ATTITUDE"]
    assert link.bad_frames == 1 and got[-1].time_boot_ms == 40
    link.close()
