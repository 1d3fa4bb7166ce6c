"""Link impairments of the fake vehicle, each measured on real traffic: the face over UDP on
127.0.0.1 with JSBSim's c172p behind it, driven frame by frame (lockstep), a pymavlink client as
the companion. Delays are in sim time and served at frame boundaries (20 ms at 50 Hz)."""

from __future__ import annotations

import os
import statistics

import pytest

os.environ["MAVLINK20"] = "1"
from conftest import free_udp_port  # noqa: E402
from pymavlink import mavutil  # noqa: E402

from plant_bridge.autopilot_face import AutopilotFace  # noqa: E402
from plant_bridge.bridge import Bridge  # noqa: E402
from plant_bridge.cli import main  # noqa: E402
from plant_bridge.clock import LockstepClock  # noqa: E402
from plant_bridge.fault_schedule import FaultSchedule  # noqa: E402
from plant_bridge.jsbsim_aircraft import JsbsimAircraft  # noqa: E402
from plant_bridge.streams import STREAM_GROUPS  # noqa: E402

M = mavutil.mavlink
ATT = M.MAVLINK_MSG_ID_ATTITUDE
FRAME_S = 0.02


class Rig:
    """Face + lockstep bridge in this process; the client hears ATTITUDE at 50 Hz."""

    def __init__(self, seed: int = 0, **link: float) -> None:
        port = free_udp_port()
        self.client = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                                 source_component=190, dialect="ardupilotmega")
        self.plant = JsbsimAircraft("c172p")
        self.face = AutopilotFace(self.plant, [f"udpout:127.0.0.1:{port}"], seed=seed)
        self.clock = LockstepClock(50.0, timeout_s=0.002)
        self.bridge = Bridge(self.plant, self.face, self.clock)
        self.face.streams.set_interval(self.face.links[0], ATT, 20_000)
        for name, value in link.items():
            self.face.set_link_param(name, value)
        self.received: list[tuple[float, object]] = []

    def run(self, frames: int, answer: bool = False) -> None:
        """Fly ``frames`` frames, keeping (vehicle time at receipt, message) of what arrives;
        ``answer``: an RC override (roll 1600) for every ATTITUDE, as a companion."""
        for _ in range(frames):
            self.bridge.run(max_frames=self.bridge.summary.frames + 1)
            while (m := self.client.recv_msg()) is not None:
                self.received.append((self.face.t_s, m))
                if answer and m.get_type() == "ATTITUDE":
                    self.client.mav.rc_channels_override_send(1, 1, 1600, *[65535] * 7)

    def of(self, mtype: str) -> list[tuple[float, object]]:
        return [(t, m) for t, m in self.received if m.get_type() == mtype]

    def lags_s(self) -> list[float]:
        """Vehicle time at receipt minus the message's, per ATTITUDE after frame 0 (which the
        first ``run`` publishes before its first frame)."""
        return [round(t - m.time_boot_ms / 1000.0, 6) for t, m in self.of("ATTITUDE")
                if m.time_boot_ms > 0]

    def close(self) -> None:
        self.face.close()
        self.client.close()


@pytest.fixture
def rig():
    made = []

    def make(**kw: float) -> Rig:
        made.append(Rig(**kw))
        return made[-1]

    yield make
    for r in made:
        r.close()


def test_no_impairment_no_lag(rig):
    r = rig()
    r.run(100)
    assert set(r.lags_s()) == {0.0} and len(r.of("ATTITUDE")) >= 99


def test_latency_downlink(rig):
    r = rig(SIM_LINK_LAT_MS=100)
    r.run(200)
    assert set(r.lags_s()) == {0.1}  # 5 frames, every message
    assert len(r.of("ATTITUDE")) >= 190


def test_latency_uplink(rig):
    """An override takes effect LAT later than without latency (on the vehicle's clock)."""
    def first_effect(r: Rig) -> float:
        r.run(5)
        sent_at = r.face.t_s
        r.client.mav.rc_channels_override_send(1, 1, 1700, *[65535] * 7)
        for _ in range(20):
            r.run(1)
            if r.face.overridden("ROLL") == 1700:
                return round(r.face.t_s - sent_at, 6)
        raise AssertionError("the override never took effect")

    plain, late = first_effect(rig()), first_effect(rig(SIM_LINK_LAT_MS=60))
    assert late - plain == pytest.approx(0.06, abs=1e-9)


def test_jitter_spreads_without_reordering(rig):
    r = rig(SIM_LINK_LAT_MS=60, SIM_LINK_JIT_MS=40)
    r.run(500)
    lags = r.lags_s()
    assert min(lags) >= 0.02 - 1e-9 and max(lags) <= 0.1 + 1e-9  # 60 +- 40 ms, to the frame
    assert len(set(lags)) >= 4 and statistics.pstdev(lags) > 0.01
    stamps = [m.time_boot_ms for _, m in r.of("ATTITUDE")]
    assert stamps == sorted(stamps)


def test_reordering_only_when_asked(rig):
    r = rig(SIM_LINK_LAT_MS=60, SIM_LINK_JIT_MS=40, SIM_LINK_REORDER=1)
    r.run(500)
    stamps = [m.time_boot_ms for _, m in r.of("ATTITUDE")]
    assert stamps != sorted(stamps)


def test_loss_downlink_and_uplink(rig):
    r = rig(SIM_LINK_LOSS=0.25)
    r.run(1000, answer=True)
    got = len(r.of("ATTITUDE")) / 1000
    assert 0.70 < got < 0.80  # 0.75, binomial sd 0.014
    answered = r.face.answers
    accepted = r.face.counters.overrides_accepted
    assert 0.70 < accepted / answered < 0.80


def test_baud_limits_the_downlink(rig):
    """At 57600 baud (5760 bytes/s) with every stream at 50 Hz (~25 kB/s offered) the vehicle
    sends at the UART's capacity and drops the rest."""
    r = rig(SIM_LINK_BAUD=57600)
    for group in STREAM_GROUPS:
        if group not in ("PARAMS", "ADSB"):
            r.face.params.set(f"SR0_{group}", 50)
    r.run(500)
    late = [m for t, m in r.received if t >= 2.0]  # the buffer full, from 2 s on
    rate = sum(len(m.get_msgbuf()) for m in late) / (r.face.t_s - 2.0)
    assert 0.85 * 5760 < rate <= 5760 * 1.02
    assert r.face.links[0].downlink.overflowed > 0


def test_same_seed_same_flight_other_seed_other_draws(rig):
    impaired = dict(SIM_LINK_LAT_MS=40, SIM_LINK_JIT_MS=20, SIM_LINK_LOSS=0.05)
    a, b, c = rig(seed=3, **impaired), rig(seed=3, **impaired), rig(seed=4, **impaired)
    for r in (a, b, c):
        r.run(300, answer=True)
    seq = [[(t, m.get_type(), getattr(m, "time_boot_ms", None)) for t, m in r.received]
           for r in (a, b, c)]
    assert seq[0] == seq[1] and seq[0] != seq[2]
    assert a.face.counters.overrides_accepted == b.face.counters.overrides_accepted


def test_lockstep_paces_on_the_frames_the_companion_sees(rig):
    """With 40 ms each way the companion answers the frames it got: no lockstep timeouts, and
    its override reaches the vehicle 40 ms after it was sent."""
    r = rig(SIM_LINK_LAT_MS=40)
    r.run(200, answer=True)
    assert r.clock.timeouts == 0
    assert r.face.counters.overrides_accepted >= 190


def test_gcs_stream_requests_reset_the_message_interval(rig):
    """As ArduPilot: REQUEST_DATA_STREAM (the emulated GCS, every 15 s) re-initialises the
    intervals of its group, a later SET_MESSAGE_INTERVAL overrides it until the next one."""
    r = rig()
    r.run(50)
    r.face.set_link_param("SIM_GCS_STRMRATE", 4)
    r.run(150)  # to t = 4 s: the GCS asked at t = 1 s
    assert r.face.params["SR0_EXTRA1"] == 4

    def rate(t0: float, t1: float) -> float:
        return sum(1 for _, m in r.of("ATTITUDE") if t0 <= m.time_boot_ms / 1e3 < t1) / (t1 - t0)

    assert rate(0.0, 1.0) == pytest.approx(50, abs=1)
    assert rate(1.5, 4.0) == pytest.approx(4, abs=0.5)
    r.client.mav.command_long_send(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, ATT, 20_000, 0, 0,
                                   0, 0, 0)
    r.run(700)  # to t = 18 s: the next request at t = 16 s
    assert rate(4.5, 15.5) == pytest.approx(50, abs=1)
    assert rate(16.5, 18.0) == pytest.approx(4, abs=0.7)


def test_request_data_stream_start_stop_as_ardupilot(rig):
    r = rig()
    r.run(5)
    r.client.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_ALL, 7, 2)  # neither 0 nor 1
    r.run(2)
    assert r.face.params["SR0_EXTRA1"] == 1
    r.client.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_ALL, 7, 1)
    r.run(2)
    assert r.face.params["SR0_EXTRA1"] == 7 and r.face.params["SR0_ADSB"] == 7
    assert r.face.params["SR0_PARAMS"] == 10  # "internal", untouched


@pytest.mark.parametrize("name, value, words", [("SIM_LINK_LAT_MS", -5, "[0, 5000]"),
                                                ("SIM_LINK_LOSS", 1.5, "[0, 1]"),
                                                ("SIM_LINK_BAUD", -1, "[0, 1e+07]")])
def test_bad_values_are_refused_with_one_line(tmp_path, capsys, name, value, words):
    scenario = tmp_path / "bad.toml"
    scenario.write_text(f'[[fault]]\nt_s = 0\nname = "{name}"\nvalue = {value}\n')
    with pytest.raises(ValueError, match=words.replace("[", r"\[").replace("+", r"\+")):
        FaultSchedule.from_toml(scenario)
    assert main(["--out", "udpout:127.0.0.1:9", "--scenario", str(scenario)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and name in err[0] and err[0].startswith("plant-bridge: error:")


def test_param_set_refuses_a_bad_value_and_sets_a_good_one(rig):
    r = rig()
    r.run(3)
    r.client.mav.param_set_send(1, 1, b"SIM_LINK_LOSS", 2.0, M.MAV_PARAM_TYPE_REAL32)
    r.run(2)
    assert r.face.params["SIM_LINK_LOSS"] == 0 and not r.face.impairment.active
    r.client.mav.param_set_send(1, 1, b"SIM_LINK_LAT_MS", 20.0, M.MAV_PARAM_TYPE_REAL32)
    r.run(2)
    assert r.face.impairment.latency_s == pytest.approx(0.02)
    values = [m.param_value for _, m in r.of("PARAM_VALUE")]
    assert values[:2] == [0.0, 20.0]


def test_scenario_entry_at_t0_sets_the_link(tmp_path, rig):
    scenario = tmp_path / "link.toml"
    scenario.write_text('[[fault]]\nt_s = 0\nname = "SIM_LINK_LAT_MS"\nvalue = 100\n')
    r = rig()
    r.bridge.schedule = FaultSchedule.from_toml(scenario)
    r.run(100)
    assert set(r.lags_s()) == {0.1}
