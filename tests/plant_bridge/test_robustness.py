"""Hostile input while flying: the fake vehicle never crashes and never misses a frame.

``plant-bridge`` runs in real time in its own process with two endpoints: the companion's
(udpout) and an open udpin port that a flooder hits with 10,000 datagrams over ~4 s: random bytes,
truncated frames, frames with a bad CRC, frames with unknown message ids, overrides from a wrong
sysid and NaN / out-of-range PARAM_SETs. Meanwhile the companion watches ATTITUDE at 50 Hz.
"""

from __future__ import annotations

import json
import os
import random
import re
import signal
import socket
import struct
import subprocess
import sys
import threading
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

M = mavutil.mavlink
N_DATAGRAMS = 10_000


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def hostile_datagrams(n: int, seed: int = 1) -> list[bytes]:
    """``n`` datagrams, five kinds in turn, from a fixed seed."""
    rng = random.Random(seed)
    mav = M.MAVLink(None, srcSystem=200, srcComponent=1)
    valid = [
        mav.heartbeat_encode(6, 8, 0, 0, 0).pack(mav),
        mav.rc_channels_override_encode(1, 1, 1900, 1900, 1900, 1900, 0, 0, 0, 0).pack(mav),
        mav.param_set_encode(1, 1, b"SIM_AIL_LOSS", float("nan"), 9).pack(mav),
        mav.param_set_encode(1, 1, b"RC_OVERRIDE_TIME", 1e9, 9).pack(mav),
        mav.command_long_encode(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0).pack(mav),  # disarm
    ]
    out = []
    for i in range(n):
        kind = i % 5
        if kind == 0:  # random bytes, sometimes starting with a MAVLink magic
            data = bytearray(rng.randbytes(rng.randint(1, 300)))
            if rng.random() < 0.5:
                data[0] = rng.choice((0xFD, 0xFE))
        elif kind == 1:  # a valid frame cut short
            f = rng.choice(valid)
            data = f[: rng.randint(1, len(f) - 1)]
        elif kind == 2:  # a bad CRC
            data = bytearray(rng.choice(valid))
            data[-1] ^= 0x5A
        elif kind == 3:  # an unknown message id, well framed
            payload = rng.randbytes(rng.randint(0, 40))
            msgid = rng.randint(60000, 0xFFFFFF)
            hdr = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, i & 0xFF, 7, 1,
                              msgid & 0xFFFF, msgid >> 16)
            data = hdr + payload + rng.randbytes(2)
        else:  # well-formed but hostile: wrong-sysid override, NaN and out-of-range params
            data = rng.choice(valid)
        out.append(bytes(data))
    return out


def test_flood_of_bad_datagrams_while_flying():
    comp_port, flood_port = free_udp_port(), free_udp_port()
    comp = mavutil.mavlink_connection(f"udpin:127.0.0.1:{comp_port}", source_system=255,
                                      source_component=190, dialect="ardupilotmega")
    proc = subprocess.Popen(
        [sys.executable, "-m", "plant_bridge.cli", "--out", f"udpout:127.0.0.1:{comp_port}",
         "--out", f"udpin:127.0.0.1:{flood_port}", "--clock", "realtime", "--armed",
         "--duration-s", "60"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    datagrams = hostile_datagrams(N_DATAGRAMS)
    stamps: list[int] = []
    try:
        assert comp.recv_match(type="HEARTBEAT", blocking=True, timeout=20) is not None
        comp.mav.command_long_send(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                   M.MAVLINK_MSG_ID_ATTITUDE, 20000, 0, 0, 0, 0, 0)
        assert comp.recv_match(type="COMMAND_ACK", blocking=True, timeout=5) is not None

        def flood() -> None:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                t0 = time.monotonic()
                for i, d in enumerate(datagrams):  # paced: 2500 per second, 50 per frame
                    s.sendto(d, ("127.0.0.1", flood_port))
                    if i % 50 == 49:
                        time.sleep(max(0.0, t0 + (i + 1) / 2500 - time.monotonic()))

        flooder = threading.Thread(target=flood)
        comp.recv_match(type="ATTITUDE", blocking=True, timeout=2)
        flooder.start()
        t_end = time.monotonic() + 5.0
        while time.monotonic() < t_end:
            m = comp.recv_match(type="ATTITUDE", blocking=True, timeout=0.5)
            if m is not None:
                stamps.append(m.time_boot_ms)
        flooder.join(timeout=10)
        assert proc.poll() is None, "plant-bridge died under the flood"
        # the parameters the flood tried to break are untouched (NaN / out of range refused)
        for name, expected in (("SIM_AIL_LOSS", 0.0), ("RC_OVERRIDE_TIME", 3.0)):
            comp.mav.param_request_read_send(1, 1, name.encode(), -1)
            end = time.monotonic() + 3
            got = None
            while time.monotonic() < end and got is None:
                m = comp.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
                if m is not None and m.param_id == name:
                    got = m.param_value
            assert got == expected, name
        hb = comp.recv_match(type="HEARTBEAT", blocking=True, timeout=3)
        assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED  # the flood's disarm was refused
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=15)
        comp.close()
    assert proc.returncode == 0, err
    # no missed frame: every 20 ms of sim time has its ATTITUDE, and at most 1 % of the frames
    # started more than one period late (the clock's overrun count, printed on exit: a wall-time
    # figure, so a scheduler's hiccup on a shared machine is allowed for; the flood's cost, had
    # it one, would be in most frames)
    assert len(stamps) > 200
    gaps = [(a, b) for a, b in zip(stamps, stamps[1:], strict=False) if b - a != 20]
    assert not gaps, (gaps[:10], err)
    frames, overruns = re.search(r"(\d+) frames, .* (\d+) overruns", err).groups()
    assert int(overruns) <= 0.01 * int(frames), err
    counters = json.loads(err.split("counters ", 1)[1].splitlines()[0])
    print(counters)
    # (nearly) all datagrams were taken in and every kind was recognised and counted
    assert counters["datagrams"] >= 0.95 * N_DATAGRAMS
    assert counters["bad_crc"] > 0 and counters["unknown_msgid"] > 0
    assert counters["truncated"] > 0
    assert counters["bad_prefix"] + counters["other_bad"] + counters["bad_length"] > 0
    assert counters["overrides_wrong_sysid"] > 0 and counters["parser_exceptions"] == 0
