"""The fast packer writes exactly pymavlink's bytes, and the link sends, counts and logs the
overrides as pymavlink's path did (signed: pymavlink's path itself)."""

import os
import random

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from companion.frame_encoder import FrameEncoder  # noqa: E402
from companion.link import Link  # noqa: E402
from companion.tlog import TlogWriter  # noqa: E402
from mission.pipe import pipe_pair  # noqa: E402

CLASSES = {cls.msgname: cls for cls in mavlink.mavlink_map.values()}
_RANGES = {"B": (0, 255), "b": (-128, 127), "H": (0, 65535), "h": (-32768, 32767),
           "I": (0, 2**32 - 1), "i": (-2**31, 2**31 - 1), "Q": (0, 2**64 - 1),
           "q": (-2**63, 2**63 - 1)}
SCALAR = [name for name, cls in sorted(CLASSES.items())
          if sum(cls.lengths) == len(cls.lengths) and "s" not in cls.unpacker.format]


def _random_args(cls, rng: random.Random) -> tuple:
    args = []
    for name in cls.fieldnames:
        code = cls.unpacker.format[1 + cls.ordered_fieldnames.index(name)]
        if rng.random() < 0.3:
            args.append(0)  # zeros: the payload's trailing bytes cut
        elif code in "fd":
            args.append(rng.choice([-0.0, rng.uniform(-1e3, 1e3), rng.gauss(0, 1e-4)]))
        else:
            args.append(rng.randint(*_RANGES[code]))
    return tuple(args)


def test_override_bytes_are_pymavlinks_for_many_values():
    cls = CLASSES["RC_CHANNELS_OVERRIDE"]
    fast = FrameEncoder(cls)
    rng = random.Random(13)
    mav = mavlink.MAVLink(None)
    for k in range(3000):
        mav.seq = rng.randint(0, 255)
        mav.srcSystem, mav.srcComponent = rng.randint(1, 255), rng.randint(1, 255)
        pwm = [rng.choice([0, 65535, 1000, 2000, rng.randint(0, 65535), rng.randint(900, 2100)])
               for _ in range(8)]
        if k % 7 == 0:
            pwm = [0] * 8  # a release: every byte but the ids zero
        target = (rng.choice([0, 1, rng.randint(0, 255)]), rng.choice([0, 1, rng.randint(0, 255)]))
        expected = mav.rc_channels_override_encode(*target, *pwm).pack(mav)
        assert fast.frame((*target, *pwm, *(0,) * 10), mav.seq, mav.srcSystem,
                          mav.srcComponent) == expected


@pytest.mark.parametrize("name", SCALAR[::7])
def test_bytes_are_pymavlinks_for_other_scalar_messages(name):
    cls = CLASSES[name]
    fast = FrameEncoder(cls)
    rng = random.Random(name)
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=191)
    for k in range(50):
        mav.seq = k * 5 % 256
        args = _random_args(cls, rng)
        assert fast.frame(args, mav.seq, 255, 191) == cls(*args).pack(mav)


def test_what_it_cannot_pack_is_refused_as_pymavlink_refuses_it():
    with pytest.raises(ValueError, match="array or string"):
        FrameEncoder(CLASSES["STATUSTEXT"])
    fast = FrameEncoder(CLASSES["RC_CHANNELS_OVERRIDE"])
    mav = mavlink.MAVLink(None)
    for bad in (65536, -1):
        args = (1, 1, bad, *(0,) * 17)
        with pytest.raises(Exception) as theirs:
            CLASSES["RC_CHANNELS_OVERRIDE"](*args).pack(mav)
        with pytest.raises(type(theirs.value)):
            fast.frame(args, 0, 1, 1)


def _sent(link_factory, overrides, tmp_path, name):
    """What a link sends for ``overrides``: the datagrams, the tlog's frames, the counters."""
    vehicle, end = pipe_pair(name)
    link = link_factory(end, tmp_path / f"{name}.tlog")
    link.target_system, link.target_component = 7, 1
    for channels in overrides:
        link.rc_override(channels)
    link.tlog.close()
    datagrams = []
    while data := vehicle.recv():
        datagrams.append(data)
    logged = (tmp_path / f"{name}.tlog").read_bytes()
    mav = link.conn.mav
    return datagrams, logged, (mav.seq, mav.total_packets_sent, mav.total_bytes_sent, link.sent)


def test_link_sends_logs_and_counts_as_pymavlinks_path(tmp_path, monkeypatch):
    rng = random.Random(5)
    overrides = [[rng.randint(900, 2100) for _ in range(rng.randint(4, 8))] for _ in range(300)]
    overrides += [[0] * 8, [65535] * 8]

    def link(end, tlog):
        return Link("pipe", sysid=255, compid=191, tlog_path=tlog, conn=end)

    monkeypatch.setattr(TlogWriter, "write", _fixed_stamp(TlogWriter.write))
    fast = _sent(link, overrides, tmp_path, "fast")

    def pymavlink_link(end, tlog):
        made = link(end, tlog)
        made._override = None  # pymavlink's own encode and send
        return made

    slow = _sent(pymavlink_link, overrides, tmp_path, "slow")
    assert fast == slow
    assert len(fast[0]) == len(overrides) and fast[2][0] == len(overrides) % 256


def _fixed_stamp(write):
    def stamped(self, frame, t_unix_s=None):
        write(self, bytes(frame), 1.0)
    return stamped


def test_a_signed_link_signs_its_overrides(tmp_path):
    key = bytes(range(32))
    vehicle, end = pipe_pair("signed")
    link = Link("pipe", sysid=255, compid=191, signing_key=key, conn=end)
    link.target_system, link.target_component = 1, 1
    link.rc_override([1500, 1600, 1200, 1400])
    frame = vehicle.recv()
    assert frame[2] & mavlink.MAVLINK_IFLAG_SIGNED and len(frame) == frame[1] + 12 + 13
    reader = mavlink.MAVLink(None)
    reader.signing.secret_key = key
    reader.signing.sign_outgoing = False
    msg = reader.decode(bytearray(frame))
    assert msg.get_signed() and (msg.chan1_raw, msg.chan2_raw, msg.chan4_raw) == (1500, 1600,
                                                                                 1400)
