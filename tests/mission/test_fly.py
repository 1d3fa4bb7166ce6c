"""``mission fly`` end to end: plant-bridge and companion as two real processes over UDP on
127.0.0.1, lockstep, short scenarios written here (30-45 s of sim time, the fault early)."""

from __future__ import annotations

import csv
import filecmp
import io
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from mission.fly import Flight, FlyError, compare, fly, progress, read_tlog, tlog_messages
from mission.fly.progress import FlightProgress, TlogClock
from mission.fly.tlog import tlog_frames
from mission.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
CONTROLLER = ROOT / "companion" / "designs" / "c172p.toml"  # the shipped design
MAVLOGDUMP = Path(sys.executable).parent / "mavlogdump.py"

needs_companion = pytest.mark.skipif(
    not (ROOT / "companion" / "cli.py").is_file() or not CONTROLLER.is_file(),
    reason="the companion process (companion/cli.py) and the shipped controller "
           f"{CONTROLLER.name} are needed to fly")

COMMANDS = """
[[command]]
t_s = 0.0
bank_deg = 0.0
sideslip_deg = 0.0
airspeed_mps = 50.0
altitude_m = 1000.0
[[command]]
t_s = 3.0
bank_deg = 20.0
[[command]]
t_s = 8.0
bank_deg = -20.0
[[command]]
t_s = 12.0
bank_deg = 0.0
airspeed_mps = 53.0
[[command]]
t_s = 21.0
altitude_m = 1010.0
"""


def write_scenario(folder: Path, duration_s: float = 30.0, fault: bool = True,
                   edit: dict[str, str] | None = None) -> Path:
    """A short flight (``short.toml``): bank steps +-20 deg, +3 m/s at 12 s, +10 m at 21 s,
    40 % aileron loss at 10 s; ``edit`` replaces values as TOML text by key
    (``{"duration_s": "-5.0"}``)."""
    lines = {
        "name": '"short"', "duration_s": repr(duration_s),
        "controller_file": f'"{CONTROLLER.as_posix()}"', "aircraft": '"c172p"',
    }
    lines.update(edit or {})
    text = textwrap.dedent(f"""
        name = {lines['name']}
        duration_s = {lines['duration_s']}
        [aircraft]
        name = {lines['aircraft']}
        airspeed_mps = 50.0
        altitude_m = 1000.0
        heading_deg = 0.0
        [controller]
        file = {lines['controller_file']}
        law = "ir_mrac"
        longitudinal = true
        [metrics]
        fault_t_s = 10.0
        airspeed_step = [12.0, 20.0]
        altitude_step = [21.0, {min(30.0, duration_s)}]
        """) + COMMANDS
    if fault:
        text += '[[fault]]\nt_s = 10.0\nname = "SIM_AIL_LOSS"\nvalue = 0.6\n'
    path = folder / "short.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """One lockstep flight of the short scenario: (scenario path, output folder, results)."""
    folder = tmp_path_factory.mktemp("fly")
    scn = write_scenario(folder)
    t0 = time.monotonic()
    results = fly(scn, None, folder / "run1", echo=False)
    print(f"30 s lockstep flight: {time.monotonic() - t0:.1f} s wall")
    return scn, folder / "run1", results


@needs_companion
def test_results_have_the_keys_and_the_loop_tracks(flown):
    scn, out, results = flown
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk == results
    for key in ("law", "bank_rms_before_deg", "bank_rms_after_deg", "sideslip_peak_deg",
                "alt_excursion_m", "airspeed_excursion_mps", "disengagements"):
        assert key in results, key
    assert results["law"] == "ir_mrac" and results["disengagements"] == []
    assert (out / "companion.tlog").stat().st_size > 0 and (out / "truth.csv").is_file()
    # every frame of the 30 s flew engaged: 1501 frames (0 .. 30 s at 50 Hz), engaged at 0
    assert results["frames"] == 1501 and results["engaged_at_s"] == [0.0]
    assert results["engaged_fraction"] > 0.99
    # the loop tracks its own reference model: bank RMS error below 3 deg before the fault and
    # 6 deg after 40 % aileron loss (commands are +-20 deg steps: a broken loop, a sign error
    # or a lost frame alignment gives errors of the size of the steps); the metrics are finite
    for key in ("bank_rms_before_deg", "bank_rms_after_deg", "sideslip_peak_deg",
                "alt_excursion_m", "airspeed_excursion_mps"):
        assert results[key] is not None and math.isfinite(results[key]), key
    assert results["bank_rms_before_deg"] < 3.0 and results["bank_rms_after_deg"] < 6.0
    assert results["sideslip_peak_deg"] < 5.0  # the envelope of a coordinated c172p


@needs_companion
def test_two_lockstep_runs_give_identical_results_and_compare_keys_by_law(flown, tmp_path):
    scn, out, results = flown
    both = compare(scn, ["ir_mrac", "nominal"], tmp_path, echo=False)
    # the same scenario flown again in lockstep: the same results.json, byte for byte
    assert both["ir_mrac"] == results
    assert (tmp_path / "ir_mrac" / "results.json").read_bytes() == \
        (out / "results.json").read_bytes()
    on_disk = json.loads((tmp_path / "compare.json").read_text())
    assert set(on_disk) == {"ir_mrac", "nominal"} and on_disk["nominal"]["law"] == "nominal"
    assert on_disk == both


@needs_companion
def test_tlog_opens_in_mavlogdump_with_vehicle_and_controller_interleaved(flown):
    _, out, _ = flown
    proc = subprocess.run([sys.executable, str(MAVLOGDUMP), "--types",
                           "ATTITUDE,RC_CHANNELS_OVERRIDE,NAMED_VALUE_FLOAT",
                           str(out / "companion.tlog")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    kinds = [ln.split(" ", 3)[2] for ln in proc.stdout.splitlines() if ln.count(" ") >= 3]
    attitudes = kinds.count("ATTITUDE")
    assert attitudes >= 1501  # the vehicle's frames (frame 0 may come several times)
    # interleaved: between two vehicle ATTITUDEs the controller's override and its internals
    # for that frame (all 1500 frames after frame 0 are answered)
    answered = sum(1 for a, b in zip(kinds, kinds[1:], strict=False)
                   if a == "ATTITUDE" and b in ("RC_CHANNELS_OVERRIDE", "NAMED_VALUE_FLOAT"))
    assert answered >= 1500, (answered, attitudes)
    assert kinds.count("RC_CHANNELS_OVERRIDE") >= 1500


@needs_companion
def test_a_lockstep_flight_over_the_pipe_is_the_flight_over_udp(flown, tmp_path):
    scn, udp_out, udp_results = flown  # the 30 s flight of test_fly, over UDP in lockstep
    t0 = time.monotonic()
    results = fly(scn, None, tmp_path, echo=False, transport="pipe")
    print(f"30 s lockstep flight over the pipe: {time.monotonic() - t0:.1f} s wall")
    # the same frames flown: results.json and the plant's truth log are byte for byte equal
    assert results == udp_results
    assert (tmp_path / "results.json").read_bytes() == (udp_out / "results.json").read_bytes()
    assert filecmp.cmp(tmp_path / "truth.csv", udp_out / "truth.csv", shallow=False)
    timing = json.loads((tmp_path / "timing.json").read_text())
    assert timing["transport"] == "pipe" and timing["clock"] == "lockstep"
    assert "1500 frames" in (tmp_path / "bridge.log").read_text()
    assert "ENGAGED" in (tmp_path / "companion.log").read_text()



CLI = textwrap.dedent("""
    import argparse, sys
    from mission import cli
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    if "fly" not in sub.choices:  # until mission/cli.py registers it
        from mission.fly import add_fly_parser
        add_fly_parser(sub)
    args = parser.parse_args(sys.argv[1:])
    sys.exit(args.func(args))
""")


def mission_fly(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", CLI, "fly", *args], capture_output=True,
                          text=True, timeout=120, cwd=cwd)


@pytest.mark.parametrize("edit,args,needle", [
    ({"duration_s": "-5.0"}, (), ": duration_s: expected"),
    ({"controller_file": '"no_such_controller.toml"'}, (), ": controller.file: expected"),
    ({"name": "42"}, (), ": name: expected"),
    ({}, ("--law", "warp"), ": --law: expected one of nominal"),
    ({}, ("--compare", "nominal,warp"), ": --compare: expected"),
])
def test_bad_scenario_is_one_line(tmp_path, edit, args, needle):
    scn = write_scenario(tmp_path, edit=edit)
    proc = mission_fly(str(scn), "--out", str(tmp_path / "out"), *args, cwd=tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert needle in lines[0] and "short.toml" in lines[0] and "Traceback" not in proc.stderr
    assert not (tmp_path / "out").exists()  # nothing started


@needs_companion
def test_a_process_that_dies_is_one_line_and_the_other_is_stopped(tmp_path):
    # the aircraft is checked by the bridge only (JSBSim): it exits 2 while the companion waits
    scn = write_scenario(tmp_path, edit={"aircraft": '"no_such_plane"'})
    proc = mission_fly(str(scn), "--out", str(tmp_path / "out"), cwd=tmp_path)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1, proc.stderr
    assert "plant-bridge exited with code 2" in lines[0] and "no_such_plane" in lines[0]
    assert (tmp_path / "out" / "bridge.log").read_text().strip()  # its output kept
    # in process: the companion (waiting for a heartbeat) is stopped, both groups are gone
    flight = Flight(load_scenario(scn), "ir_mrac", tmp_path / "again")
    with flight, pytest.raises(FlyError, match="plant-bridge exited"):
        flight.wait(timeout_s=60)
    for p in (flight.bridge, flight.companion):
        assert p.poll() is not None
        with pytest.raises(ProcessLookupError):
            os.killpg(p.pid, 0)


def truth_rows(path: Path) -> list[dict[str, float]]:
    with path.open() as f:
        return [{k: float(v) for k, v in r.items() if v not in ("",)} for r in csv.DictReader(f)]


def wait_for_sim_time(flight: Flight, t_s: float, timeout_s: float = 60.0) -> None:
    """Until the truth log (flushed each sim second) reaches ``t_s``."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        assert flight.bridge.poll() is None and flight.companion.poll() is None
        if flight.truth_log.is_file():
            text = flight.truth_log.read_text()
            last = text.rstrip("\n").rsplit("\n", 1)[-1].split(",")
            if len(last) > 2 and last[1].replace(".", "", 1).isdigit() and float(last[1]) >= t_s:
                return
        time.sleep(0.05)
    raise AssertionError(f"the flight did not reach {t_s} s of sim time")


@needs_companion
def test_killed_companion_the_stabilizer_takes_over_and_keeps_flying(tmp_path):
    scn = write_scenario(tmp_path, duration_s=45.0, fault=False)
    flight = Flight(load_scenario(scn), "ir_mrac", tmp_path / "out")
    with flight:
        wait_for_sim_time(flight, 8.0)
        os.killpg(flight.companion.pid, signal.SIGKILL)
        # the bridge times out 3 frames (2 s each), then runs free to the scenario's end
        assert flight.bridge.wait(timeout=120) == 0
    rows = truth_rows(flight.truth_log)
    start_alt = rows[0]["alt_msl_m"]
    roll_pwm = [r["rc_roll_pwm"] for r in rows]
    assert roll_pwm[int(5.0 * 50)] > 0  # the companion was flying the aileron at 5 s
    released = next(i for i in range(len(rows)) if i > 250 and roll_pwm[i] == 0)
    channels = ("rc_roll_pwm", "rc_pitch_pwm", "rc_throttle_pwm", "rc_yaw_pwm")
    last_set = max(i for i in range(1, released)
                   if any(rows[i][c] != rows[i - 1][c] for c in channels))
    lapse_s = rows[released]["t_s"] - rows[last_set]["t_s"]
    print(f"overrides lapsed {lapse_s:.2f} s after the last one set (RC_OVERRIDE_TIME 3 s)")
    # the override lapses RC_OVERRIDE_TIME = 3 s (sim) after it was last set. The last set is
    # seen as the last change of any overridden channel's (integer) PWM: the elevator's and the
    # throttle's change every frame or two (the aileron alone, on the cautious gains of the delay
    # prior, held one PWM for about 0.8 s before the kill once), so the last change is up to a few
    # frames before the last message
    assert 2.9 <= lapse_s <= 3.2
    t_rel = rows[released]["t_s"]
    later = next(r for r in rows if r["t_s"] >= t_rel + 30.0)
    assert all(r["rc_pitch_pwm"] == 0 and r["rc_throttle_pwm"] == 0 and r["rc_yaw_pwm"] == 0
               for r in rows[released:])
    # 30 s after the take-over: wings level (5 deg) and above the start altitude - 100 m,
    # flying (airspeed within 10 m/s of the 50 m/s trim the stabilizer holds)
    assert abs(math.degrees(later["roll_rad"])) < 5.0
    assert later["alt_msl_m"] > start_alt - 100.0
    assert abs(later["airspeed_cas_mps"] - 50.0) < 10.0


@needs_companion
def test_frozen_telemetry_releases_every_channel_within_half_a_second(tmp_path):
    scn = write_scenario(tmp_path, duration_s=25.0, fault=False)
    # real time: a lockstep simulator stopped flies nothing (the companion waits 10 s for it,
    # tests/companion/test_lockstep_load.py); a real vehicle gone silent is the case here
    flight = Flight(load_scenario(scn), "ir_mrac", tmp_path / "out", realtime=True)
    with flight:
        wait_for_sim_time(flight, 5.0)
        os.killpg(flight.bridge.pid, signal.SIGSTOP)  # the vehicle goes silent for 1 s
        time.sleep(1.0)
        os.killpg(flight.bridge.pid, signal.SIGCONT)
        flight.wait(timeout_s=120)
    last_rx = None
    disengaged = release = None
    for stamp, m in tlog_messages(flight.tlog, wanted=None):
        src = m.get_srcSystem()
        if disengaged is None:
            if src == 1:
                last_rx = stamp
            elif m.get_type() == "STATUSTEXT" and "DISENGAGED" in m.text:
                disengaged = (stamp, m.text)
        elif m.get_type() == "RC_CHANNELS_OVERRIDE" and src == 255:
            if all(getattr(m, f"chan{i}_raw") == 0 for i in range(1, 9)):
                release = stamp
                break
    assert disengaged is not None and "stale" in disengaged[1], disengaged
    assert release is not None
    silence = release - last_rx
    print(f"{disengaged[1]!r}; all channels released {silence * 1e3:.0f} ms after the last "
          "telemetry")
    # released within 0.5 s of the last telemetry (the companion's staleness limit is 0.3 s)
    # and not before the telemetry was stale (a release without cause would be a bug too)
    assert 0.25 <= silence <= 0.5
    # the bridge saw the release: from the frame after the freeze (vehicle time of the
    # disengagement) no override is in force, the stabilizer holds the aircraft
    t_dis = next(t for t, text in read_tlog(flight.tlog).events if "DISENGAGED" in text)
    after = [r for r in truth_rows(flight.truth_log) if r["t_s"] > t_dis + 0.05]
    assert after and all(r["rc_roll_pwm"] == 0 and r["rc_pitch_pwm"] == 0
                         and r["rc_throttle_pwm"] == 0 and r["rc_yaw_pwm"] == 0 for r in after)


def test_bridge_holds_frame_zero_until_the_companion_answers(tmp_path):
    """``plant-bridge --wait-for-companion-s``: nothing is flown before the first override, a
    peer that binds late still hears frame 0, and without a companion the wait ends."""
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil

    from mission.fly import free_udp_port

    port = free_udp_port()
    log = tmp_path / "truth.csv"
    bridge = subprocess.Popen(
        [sys.executable, "-m", "plant_bridge.cli", "--out", f"udpout:127.0.0.1:{port}",
         "--clock", "lockstep", "--lockstep-timeout-s", "2", "--armed", "--duration-s", "2",
         "--wait-for-companion-s", "30", "--truth-log", str(log)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    client = None
    try:
        time.sleep(2.5)  # the bridge is up (JSBSim loaded) and holding; nobody listens yet
        assert bridge.poll() is None
        client = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                            source_component=191, dialect="ardupilotmega")
        t0 = time.monotonic()
        hb = client.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
        # re-sent every 0.2 s: a late peer hears the heartbeat within a resend (+ margin)
        assert hb is not None and time.monotonic() - t0 < 1.0
        client.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                     mavutil.mavlink.MAVLINK_MSG_ID_ATTITUDE, 20000, 0, 0, 0, 0,
                                     0)
        first = client.recv_match(type="ATTITUDE", blocking=True, timeout=5)
        assert first is not None and first.time_boot_ms == 0  # still frame 0 after 2.5 s
        time.sleep(0.5)
        assert log.read_text() == ""  # not one frame flown without the companion
        stamps = []
        client.mav.rc_channels_override_send(1, 1, *[65535] * 8)
        while len(stamps) < 100:
            m = client.recv_match(type="ATTITUDE", blocking=True, timeout=5)
            assert m is not None
            if m.time_boot_ms == 0:
                continue  # a frame-0 re-send that crossed our answer
            stamps.append(m.time_boot_ms)
            client.mav.rc_channels_override_send(1, 1, *[65535] * 8)
        # from the first answer on, one frame per answer, from frame 1
        assert stamps == list(range(20, 2001, 20))
        _, err = bridge.communicate(timeout=30)
    finally:
        if bridge.poll() is None:
            bridge.kill()
            bridge.communicate()
        if client is not None:
            client.close()
    assert bridge.returncode == 0 and "companion answered" in err, err
    rows = list(csv.DictReader(log.open()))
    assert len(rows) == 100 and rows[0]["t_s"] == "0.02"

    # no companion: after the wait the bridge goes on as without it (free runs to the end)
    proc = subprocess.run(
        [sys.executable, "-m", "plant_bridge.cli", "--out", f"udpout:127.0.0.1:{port}",
         "--clock", "lockstep", "--lockstep-timeout-s", "0.01", "--duration-s", "1",
         "--wait-for-companion-s", "0.5"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0 and "50 frames" in proc.stderr and "no companion" in proc.stderr


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@needs_companion
def test_tlog_clock_follows_a_growing_tlog_to_the_flight_s_last_frame(flown, tmp_path):
    """The progress line's simulated time: read from a tlog written in pieces cut anywhere
    (mid-record too), it only grows and ends at the flight's last vehicle frame."""
    _, out, results = flown
    data = (out / "companion.tlog").read_bytes()
    growing = tmp_path / "growing.tlog"
    clock = TlogClock(growing)
    assert clock.read() == 0.0  # not written yet
    seen = []
    with growing.open("wb") as f:
        for cut in range(0, len(data), 99_991):
            f.write(data[cut:cut + 99_991])
            f.flush()
            seen.append(clock.read())
    assert seen == sorted(seen) and len(set(seen)) > 3
    assert seen[-1] == results["vehicle_time_s"]
    # a log cut inside a frame's header (a killed writer) ends at the last whole frame
    starts = [start for start, _, _ in tlog_frames(data)]
    for cut in (3, 5, 9):
        (tmp_path / "cut.tlog").write_bytes(data[:starts[100] + cut])
        assert len(list(tlog_messages(tmp_path / "cut.tlog", wanted=None))) == 100


def test_progress_line_on_a_terminal_only(tmp_path, monkeypatch):
    monkeypatch.setattr(progress, "UPDATE_S", 0.0)
    terminal, log = _Terminal(), io.StringIO()
    for stream in (terminal, log):
        line = FlightProgress("short / ir_mrac", 8.0, tmp_path / "none.tlog", stream)
        line.tick()
        line.close()
    assert log.getvalue() == ""  # a redirected stderr stays clean
    text = terminal.getvalue()
    assert text.startswith("\rfly short / ir_mrac [") and text.endswith("\n")
    assert "0.0/8.0 s simulated" in text and "real time" in text


def test_version_is_the_distribution_s(capsys):
    from importlib.metadata import version

    from mission.cli import main

    with pytest.raises(SystemExit) as end:
        main(["--version"])
    assert end.value.code == 0
    assert capsys.readouterr().out.strip() == f"mission {version('irmrac-companion')} " \
                                              "(irmrac-companion)"


@pytest.mark.parametrize("command", ["fly", "campaign", "margin", "reproduce", "bench"])
def test_every_option_has_help_and_shows_its_default(command):
    import argparse

    from mission.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    parser = sub.choices[command]
    text = " ".join(parser.format_help().split())
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        assert action.help, f"mission {command} {action.dest}: no help"
        if action.default is not None and action.default is not False:
            assert f"(default: {action.default})" in text, (command, action.dest)


def test_an_error_names_the_subcommand(tmp_path, capsys):
    """An unwritable output folder (a file in its place): one line, ``mission fly: error:``."""
    from mission.cli import main

    blocker = tmp_path / "out"
    blocker.write_text("a file, not a folder")
    assert main(["fly", "--transport", "pipe", "--out", str(blocker / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mission fly: error:"), err
    assert str(blocker) in err[0]


@needs_companion
def test_mission_fly_on_a_terminal_shows_its_progress(tmp_path):
    """``mission fly`` with stderr on a terminal (a pty): the progress line, updated in place,
    reaches the scenario's end; the summary still goes to stdout."""
    import pty
    import threading

    scn = write_scenario(tmp_path)
    main_fd, term_fd = pty.openpty()
    shown = bytearray()

    def read_terminal() -> None:
        while True:
            try:
                chunk = os.read(main_fd, 65536)
            except OSError:  # the terminal's other end is closed: all read
                return
            if not chunk:
                return
            shown.extend(chunk)

    reader = threading.Thread(target=read_terminal, daemon=True)
    reader.start()
    try:
        proc = subprocess.run([sys.executable, "-m", "mission.cli", "fly", str(scn), "--out",
                               str(tmp_path / "out")], stderr=term_fd, stdout=subprocess.PIPE,
                              text=True, timeout=120, cwd=tmp_path)
    finally:
        os.close(term_fd)
        reader.join(10)
        os.close(main_fd)
    assert proc.returncode == 0, bytes(shown)
    updates = [u.strip() for u in shown.decode().replace("\n", "\r").split("\r") if u.strip()]
    assert len(updates) > 2 and all(u.startswith("fly short / ir_mrac [") for u in updates)
    assert "30.0/30.0 s simulated" in updates[-1] and "real time" in updates[-1], updates
    assert "bank_rms_before_deg" in proc.stdout


def test_companion_options_are_for_the_companion_s_process_only(tmp_path):
    with pytest.raises(FlyError, match="over UDP only"):
        fly(None, "nominal", tmp_path, echo=False, transport="pipe",
            companion_options=("--cpu", "0"))
    assert not (tmp_path / "companion.tlog").exists()
