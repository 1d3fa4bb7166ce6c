"""What a user can get wrong, each one clear line (issue 11 items 7, 8, 11, 12, issue 14):
serial links, signals while connecting, bad numbers on the command line, [safety] values out of
their stated ranges, schedules beyond the controller's [commands] limits."""

import importlib.metadata
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from companion.config import ConfigError
from companion.controller_config import load_controller
from companion.link import Link
from companion.schedule import CommandSchedule

ROOT = Path(__file__).resolve().parents[2]
C172P = ROOT / "companion" / "designs" / "c172p.toml"


def run(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "companion.cli", *args], capture_output=True,
                          text=True, timeout=timeout)


def test_pyserial_is_a_dependency():
    requires = importlib.metadata.requires("irmrac-companion") or []
    assert any(re.match(r"pyserial\b", r) for r in requires)


def test_serial_link_over_a_pseudo_terminal():
    """The serial path (pymavlink over pyserial) on a pty pair: the vehicle's heartbeat is
    heard, our override reaches the other end."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    master, slave = os.openpty()
    link = Link(f"{os.ttyname(slave)},115200")
    vehicle = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    stop = threading.Event()

    def beat():
        while not stop.is_set():
            os.write(master, vehicle.heartbeat_encode(1, 3, 129, 0, 4).pack(vehicle))
            time.sleep(0.1)

    t = threading.Thread(target=beat, daemon=True)
    t.start()
    try:
        link.wait_vehicle(5.0)
        assert (link.target_system, link.target_component) == (1, 1)
        link.rc_override([1600, 1500, 1000, 1500])
        parser = mavlink.MAVLink(None)
        got = []
        deadline = time.monotonic() + 5
        while not any(m.get_type() == "RC_CHANNELS_OVERRIDE" for m in got) \
                and time.monotonic() < deadline:
            got += parser.parse_buffer(os.read(master, 4096)) or []
        assert [m.chan1_raw for m in got if m.get_type() == "RC_CHANNELS_OVERRIDE"] == [1600]
    finally:
        stop.set()
        t.join(2)
        link.close()
        os.close(master)
        os.close(slave)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_connecting_ends_it_at_once(udp_port, sig):
    proc = subprocess.Popen([sys.executable, "-m", "companion.cli", "--connect",
                             f"udpin:127.0.0.1:{udp_port}", "--connect-timeout-s", "60"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(3.0)  # imported and waiting for a heartbeat
    t0 = time.monotonic()
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert time.monotonic() - t0 < 5.0  # not the 60 s timeout
    assert proc.returncode == 1 and "stopped before the vehicle was found" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("args", [["--connect-timeout-s", "nan"], ["--duration-s", "nan"],
                                  ["--duration-s", "-1"], ["--connect-timeout-s", "inf"]])
def test_non_finite_times_are_refused(args):
    proc = run(*args)
    assert proc.returncode == 2 and "finite number of seconds" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_version_and_defaults_in_help():
    proc = run("--version")
    assert proc.returncode == 0
    assert proc.stdout.strip() == f"companion {importlib.metadata.version('irmrac-companion')}"
    helptext = run("--help").stdout
    assert "(default: udpin:0.0.0.0:14550)" in helptext and "(default: 30.0)" in helptext


@pytest.mark.parametrize("key,value", [("max_bank_rad", "100"), ("engage_mode", "99"),
                                       ("stale_s", "1e9"), ("switch_channel", "40")])
def test_safety_values_out_of_range_name_file_and_key(tmp_path, key, value):
    text = re.sub(rf"(?m)^{key} = .*$", f"{key} = {value}", C172P.read_text())
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as err:
        load_controller(path)
    assert str(err.value).startswith(f"{path}: safety.{key}: expected ")
    proc = run("--controller", str(path), "--connect", "udpin:127.0.0.1:1")
    assert proc.returncode == 2 and f"safety.{key}" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("entry,key", [("bank_deg = 170.0", "bank_deg"),
                                       ("airspeed_mps = -10.0", "airspeed_mps")])
def test_a_schedule_beyond_the_command_limits_is_refused_at_load(tmp_path, entry, key):
    path = tmp_path / "scn.toml"
    path.write_text(f"[[command]]\nt_s = 0.0\nbank_deg = 0.0\n[[command]]\nt_s = 5.0\n{entry}\n")
    with pytest.raises(ConfigError, match=rf"command\[1\]\.{key}: expected .*\[commands\]"):
        CommandSchedule.from_file(path).check(load_controller(C172P).commands)
    proc = run("--schedule", str(path), "--connect", "udpin:127.0.0.1:1")
    assert proc.returncode == 2 and f"command[1].{key}" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_a_long_reason_is_sent_whole_in_chunks(udp_port):
    """STATUSTEXT carries 50 bytes: a longer reason goes as MAVLink 2 chunks (same id,
    chunk_seq 0, 1, ...) that join to the whole text."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    link = Link(f"udpout:127.0.0.1:{udp_port}")
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", udp_port))
    s.settimeout(2.0)
    text = "companion: DISENGAGED: vehicle not following overrides for 0.52 s (SYSID_MYGCS?)"
    try:
        link.statustext(text)
        parser = mavlink.MAVLink(None)
        msgs = []
        while len(msgs) < 2:
            msgs += parser.parse_buffer(s.recv(65535)) or []
    finally:
        s.close()
        link.close()
    assert len({m.id for m in msgs}) == 1 and [m.chunk_seq for m in msgs] == [0, 1]
    assert "".join(m.text for m in msgs) == text
