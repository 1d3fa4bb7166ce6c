"""The companion's loop: telemetry in, one control frame per ATTITUDE, overrides out.

At connect: wait for the vehicle's heartbeat (``companion.link``: the expected autopilot, and
say which), read SYSID_MYGCS, RC_OVERRIDE_TIME, RCMAP_*, RCn_* and SERVOn_* (a SYSID_MYGCS
different from our sysid is said loudly: ArduPilot would ignore every override), and request
the streams the loops need with SET_MESSAGE_INTERVAL.

Each ATTITUDE from the vehicle is one frame: every sample passes the gate first
(``companion.gate``: a rejected one is not folded in; engaged, the last override is held and
the law not stepped; ``MAX_CONSECUTIVE`` in a row disengage). Of the frames a read brings,
only the newest is flown (a backlog after a stall is dropped, and counted); engaged, a frame
more than ``stale_s`` of vehicle time after the last one flown (the companion stalled while the
vehicle flew on) disengages. The supervisor decides whether we fly; engaged,
the ``FlightController`` (built afresh at every engagement) computes the surfaces from the
latest telemetry and the input the autopilot reports it applied (SERVO_OUTPUT_RAW), and an
RC_CHANNELS_OVERRIDE goes out at once. Once engaged, RC_CHANNELS must show the overrides and
SERVO_OUTPUT_RAW follow them (``companion.obedience``). A vehicle restart (its clock back to a
low value, confirmed by a second frame) disengages, re-reads the parameters and re-requests
the streams; only a pilot's act engages again. Each required stream's rate is measured on the
vehicle clock (``companion.streams``): below 90% of the design's it is asked for again at once;
not back within 0.5 s, the companion hands back; it never engages on a measured rate below.
Disengaged, every channel is released (0) for a few frames. Engage and disengage are announced
in STATUSTEXT (and so in the tlog) with the full reason.

The command schedule runs from the first engagement (``schedule_clock="engaged"``) or on the
vehicle's clock (``"vehicle"``); ``duration_s`` is a vehicle time (continued across restarts).

Commands come from the scenario's schedule (tests) or from the ground, addressed to our
sysid/compid: SET_ATTITUDE_TARGET (bank = the quaternion's roll; sideslip = its yaw angle, a
convention of this companion, since the message has no sideslip field), MAV_CMD_DO_CHANGE_SPEED
(airspeed, param2 m/s) and MAV_CMD_DO_CHANGE_ALTITUDE (param1 m), each checked against the
controller file's [commands] limits and acknowledged (ACCEPTED or DENIED); refusals are said
at most once a second, with the count.

Published every frame (NAMED_VALUE_FLOAT, names of at most 10 characters; see ``PUBLISHED``)
and weight vectors as DEBUG_FLOAT_ARRAY, so that one tlog holds the flight and the controller.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from . import link as mavlink_link
from .actuators import ChannelMap, needed_params
from .control.validation import NonFiniteError
from .controller_config import ControllerConfig
from .core import Commands, FlightController, Measurement
from .gate import MAX_CONSECUTIVE, SampleGate
from .obedience import OverrideMonitor
from .schedule import CommandSchedule
from .streams import StreamRates
from .supervisor import REQUIRED_SOURCES, Supervisor
from .telemetry import VehicleState

mavlink = mavlink_link.mavlink

# NAMED_VALUE_FLOAT name -> the internal it carries (documented in the README)
PUBLISHED = {
    "lat_phi_r": ("lat.x_r", 3), "lat_bet_r": ("lat.x_r", 0),
    "lat_e_phi": ("lat.e", 3), "lat_e_bet": ("lat.e", 0),
    "lat_ua_ad": ("lat.Delta_hat", 0), "lat_ur_ad": ("lat.Delta_hat", 1),
    "lat_df_a": ("lat.Delta_f", 0), "lat_df_r": ("lat.Delta_f", 1),
    "lon_Hs": ("lon.H_s", None), "lon_Ls": ("lon.L_s", None),
    "lon_Hs_r": ("lon.H_s_ref", None), "lon_Ls_r": ("lon.L_s_ref", None),
    "lon_gam_c": ("lon.gamma_cmd", None), "lon_th_c": ("lon.theta_cmd", None),
    "lon_dth_n": ("lon.delta_th_nominal", None), "lon_dth_a": ("lon.delta_th_adaptive", None),
    "lon_de_n": ("lon.delta_e_nominal", None), "lon_de_a": ("lon.delta_e_adaptive", None),
}
STREAMS = ("ATTITUDE", "VFR_HUD", "AOA_SSA", "GLOBAL_POSITION_INT", "SERVO_OUTPUT_RAW")
RELEASE_FRAMES = 3
SCHEDULE_CLOCKS = ("engaged", "vehicle")
NOTICE_EVERY_S = 1.0
MAX_EVENTS = 1000


class Notices:
    """At most one line per kind every ``NOTICE_EVERY_S`` (wall), with the count since."""

    def __init__(self) -> None:
        self._last: dict[str, float] = {}
        self._count: dict[str, int] = {}

    def due(self, kind: str, now: float) -> int:
        """0 if this one is to be counted only; else the number of them the line covers."""
        self._count[kind] = self._count.get(kind, 0) + 1
        if now - self._last.get(kind, -math.inf) < NOTICE_EVERY_S:
            return 0
        self._last[kind] = now
        return self._count.pop(kind)


class Companion:
    """Connects, then flies frame by frame until stopped."""

    def __init__(self, link: mavlink_link.Link, config: ControllerConfig, *,
                 schedule: CommandSchedule | None = None, longitudinal: bool = True,
                 say: Callable[[str], None] = print, engage_now: bool = False,
                 schedule_clock: str = "engaged") -> None:
        if schedule_clock not in SCHEDULE_CLOCKS:
            raise ValueError(f"schedule clock must be one of {SCHEDULE_CLOCKS}")
        self.link = link
        self.config = config
        self.schedule = schedule
        self.schedule_clock = schedule_clock
        self.longitudinal = longitudinal
        self.say = say
        self.state = VehicleState()
        self.supervisor = Supervisor(config.safety, engage_now=engage_now)
        lat = config.lateral
        self.gate = SampleGate(lat.A_p, lat.B_p, config.trim.aileron, config.trim.rudder)
        self.controller: FlightController | None = None
        self.channels = ChannelMap.from_params({})
        self.monitor = OverrideMonitor(self.channels)
        self.rates = StreamRates({name: config.rate_hz for name in REQUIRED_SOURCES})
        self.notices = Notices()
        self._flew = False
        self.dropped_frames = 0
        self.clock_events = 0  # confirmed restarts and jumps of the vehicle clock
        self._flight_ms = 0  # vehicle time, continued across restarts
        self._engaged_at_ms: int | None = None  # flight time of the first engagement
        self._last_override: list[int] | None = None
        self._flown_ms = 0  # flight time of the last frame flown
        self._said_waiting = False
        self.ground = Commands(airspeed_mps=config.longitudinal.trim_airspeed_cas_mps,
                               altitude_m=config.longitudinal.model.altitude_m)
        self.events: list[tuple[float, str]] = []
        self.frames = 0
        self.latency_us: list[float] = []
        self._release_left = 0
        self._stop = False
        self._last_frame_ms: int | None = None
        self._answered_at = -math.inf
        self._spare = self._new_controller()

    # --- connection ---------------------------------------------------------------------

    def connect(self, timeout_s: float = 30.0) -> dict[str, float]:
        """Wait for the vehicle (a stop request ends the wait), read its parameters and ask
        for the streams."""
        link = self.link
        link.stopped = lambda: self._stop
        link.wait_vehicle(timeout_s)
        self._announce(f"locked onto {link.vehicle_text()}", mavlink.MAV_SEVERITY_INFO)
        return self._setup(min(10.0, timeout_s))

    def _setup(self, timeout_s: float) -> dict[str, float]:
        link = self.link
        params = link.read_params(["SYSID_MYGCS", "RC_OVERRIDE_TIME", *needed_params()],
                                  timeout_s=timeout_s)
        mygcs = params.get("SYSID_MYGCS")
        if mygcs is None:
            self._announce("vehicle did not report SYSID_MYGCS: overrides may be ignored",
                           mavlink.MAV_SEVERITY_WARNING)
        elif int(mygcs) != link.sysid:
            self._announce(f"SYSID_MYGCS={int(mygcs)} but companion sysid={link.sysid}: "
                           "ArduPilot will ignore our overrides", mavlink.MAV_SEVERITY_CRITICAL)
        self.channels = ChannelMap.from_params(params)
        self._flew = self.flew
        self.monitor = OverrideMonitor(self.channels)
        for name in STREAMS:
            link.set_message_interval(getattr(mavlink, f"MAVLINK_MSG_ID_{name}"),
                                      self.config.rate_hz)
        link.set_message_interval(mavlink.MAVLINK_MSG_ID_RC_CHANNELS, 10.0)
        return params

    # --- running ------------------------------------------------------------------------

    @property
    def flew(self) -> bool:
        """True once the vehicle has followed one of our overrides."""
        return self._flew or self.monitor.followed

    def request_stop(self) -> None:
        """Safe from a signal handler: the loop ends at its next iteration."""
        self._stop = True

    def run(self, duration_s: float | None = None) -> None:
        """Fly until stopped or until the vehicle time (continued across restarts) reaches
        ``duration_s``."""
        link = self.link
        try:
            while not self._stop:
                link.heartbeat_if_due()
                messages = link.poll(0.02)
                now = time.monotonic()
                last = max((i for i, m in enumerate(messages) if m.get_type() == "ATTITUDE"
                            and self._from_vehicle(m)), default=-1)
                framed = False
                for i, msg in enumerate(messages):
                    # a frame at the newest ATTITUDE, with what was folded in before it: the
                    # same data whatever the batching of the reads (lockstep runs repeat
                    # exactly); older ATTITUDEs of the same read are a backlog, folded only
                    verdict = self._receive(msg, now)
                    if verdict is None:
                        continue
                    if i < last:
                        self.dropped_frames += verdict == "frame"
                    elif verdict == "frame":
                        self._frame(getattr(msg, "t_rx", now))
                        framed = True
                    elif verdict == "rejected":
                        self._hold(now)
                        framed = True
                if not framed and self.supervisor.engaged:
                    self._check_only(now)
                if duration_s is not None and self._flight_ms / 1000.0 >= duration_s:
                    break
        finally:
            event = self.supervisor.stop()
            if event:
                self._announce(event)
            self._release(RELEASE_FRAMES)

    def vehicle_time(self) -> float:
        """Vehicle time in seconds (ATTITUDE.time_boot_ms): the clock of the plant's fault
        schedule, and of the command schedule with ``schedule_clock="vehicle"``."""
        return self.state.vehicle_time_ms / 1000.0

    def _from_vehicle(self, msg) -> bool:
        return (msg.get_srcSystem(), msg.get_srcComponent()) == (self.link.target_system,
                                                                 self.link.target_component)

    def _receive(self, msg, now: float) -> str | None:
        """Fold one message in. For an ATTITUDE: "frame" (a new frame to fly), "rejected"
        (implausible: hold), "repeat" (a frame already answered), or "restart"."""
        kind = msg.get_type()
        if kind in ("COMMAND_LONG", "SET_ATTITUDE_TARGET"):
            self._ground_command(msg)
            return None
        if not self._from_vehicle(msg):
            return None
        t_rx = getattr(msg, "t_rx", now)
        if kind == "ATTITUDE":
            return self._attitude(msg, t_rx)
        if kind in ("VFR_HUD", "AOA_SSA"):
            verdict = self.gate.air_data(kind, msg, self.state.vehicle_time_ms)
            if not verdict.ok:
                self._notice("rejected", f"rejected {verdict.reason}", now)
                return None
        source = self.state.update(msg, t_rx)
        if source is not None:
            self.rates.arrived(source, self.state.vehicle_time_ms / 1000.0)
        if self.supervisor.engaged and source == "SERVO_OUTPUT_RAW":
            self.monitor.servo(self._flight_ms / 1000.0, self.state.servo_pwm)
        elif self.supervisor.engaged and source == "RC_CHANNELS":
            self.monitor.rc_channels(self._flight_ms / 1000.0, self.state.rc_pwm)
        return None

    def _attitude(self, msg, t_rx: float) -> str:
        s = self.state
        applied = self.channels.applied(s.servo_pwm)
        verdict = self.gate.attitude(msg, s.beta, (applied["aileron"], applied["rudder"]))
        if verdict.repeat:
            # a vehicle repeating a frame we did not answer is waiting for that answer
            if self._last_frame_ms is None or msg.time_boot_ms > self._last_frame_ms:
                s.update(msg, t_rx)
                return "frame"
            return "repeat"
        if verdict.clock_event:
            self._clock_event(verdict.clock_event, msg)
            s = self.state
        elif verdict.clock_ok:
            self._flight_ms = (self._flight_ms + msg.time_boot_ms - s.vehicle_time_ms
                               if "ATTITUDE" in s.received_vehicle_ms or self.clock_events
                               else msg.time_boot_ms)
        if not verdict.ok:
            if verdict.clock_ok:
                s.vehicle_time_ms = msg.time_boot_ms
            self._notice("rejected", f"rejected {verdict.reason}", t_rx)
            return "rejected"
        s.update(msg, t_rx)
        self.rates.arrived("ATTITUDE", s.vehicle_time_ms / 1000.0)
        return "frame"

    def _clock_event(self, event: str, msg) -> None:
        """A confirmed restart or jump of the vehicle's clock: hand back, forget the old
        clock, ask for parameters and streams again, and wait for the pilot."""
        reason = (f"vehicle restarted (clock {self.state.vehicle_time_ms} -> "
                  f"{msg.time_boot_ms} ms)" if event == "restart" else
                  f"vehicle clock jumped {self.state.vehicle_time_ms} -> {msg.time_boot_ms} ms")
        self.clock_events += 1
        self.supervisor.require_act()
        if self.supervisor.engaged:
            self._on_event(self.supervisor.update(self.state, time.monotonic(), extra=reason))
            self._release()
        else:
            self._announce(reason, mavlink.MAV_SEVERITY_WARNING)
        self.state = VehicleState(armed=self.state.armed, custom_mode=self.state.custom_mode)
        self.rates.reset()
        self._last_frame_ms = None
        self._answered_at = -math.inf
        self._setup(2.0)

    def _hold(self, now: float) -> None:
        """An implausible frame: the law is not stepped; engaged, the last override holds
        (and answers a lockstep vehicle); too many in a row disengage."""
        if not self.supervisor.engaged:
            return
        if self.gate.consecutive >= MAX_CONSECUTIVE:
            self._on_event(self.supervisor.update(
                self.state, now, extra=f"{self.gate.consecutive} implausible samples in a row "
                f"(last: {self.gate.last_reason})"))
            self._release()
        elif self._last_override is not None:
            self.link.rc_override(self._last_override)
            self._answered_at = time.monotonic()

    def _notice(self, kind: str, text: str, now: float) -> None:
        n = self.notices.due(kind, now)
        if n:
            self._announce(text if n == 1 else f"{text} ({n} since the last notice)",
                           mavlink.MAV_SEVERITY_WARNING)

    def _new_controller(self) -> FlightController:
        """A fresh controller, built (and its first step's one-off costs paid on a throwaway
        twin) while not flying, so that an engagement frame costs no more than any other."""
        warm = FlightController(self.config, longitudinal=self.longitudinal)
        t = self.config.trim
        model = self.config.longitudinal.model
        warm.step(Measurement(roll=0.0, pitch=model.theta_rad, p=0.0, q=0.0, r=0.0,
                              airspeed=self.config.longitudinal.trim_airspeed_cas_mps,
                              altitude=model.altitude_m,
                              climb=0.0, alpha=model.alpha_rad, beta=0.0,
                              applied={"aileron": t.aileron, "elevator": t.elevator,
                                       "rudder": t.rudder, "throttle": t.throttle}),
                  self.ground)
        warm.internals()
        return FlightController(self.config, longitudinal=self.longitudinal)

    def _check_only(self, now: float) -> None:
        """Between frames: notice stale telemetry even when no ATTITUDE arrives, and release
        at once (not at the next frame, which may never come)."""
        event = self.supervisor.update(self.state, now, answered_at=self._answered_at)
        if event:
            self._on_event(event)
            self._release()

    def _stream_rates(self) -> str | None:
        """Ask again at once for a stream below its design rate; the reason not to fly (a
        measured rate below it) if any."""
        ask, failure = self.rates.check(self._flight_ms / 1000.0)
        for name in ask:
            self.link.set_message_interval(getattr(mavlink, f"MAVLINK_MSG_ID_{name}"),
                                           self.config.rate_hz)
            self._notice(f"rate {name}", f"{name} at {self.rates.rate(name):.1f} Hz: asked "
                         f"again for {self.config.rate_hz:.0f} Hz", time.monotonic())
        if failure or self.supervisor.engaged:
            return failure
        low = self.rates.below()
        return next((f"{n} at {r:.1f} Hz, below the design's {self.config.rate_hz:.0f} Hz"
                     for n, r in low.items()), None)

    def _frame(self, t_rx: float) -> None:
        self.frames += 1
        failure = self._stream_rates()
        if self.supervisor.engaged:
            gap = (self._flight_ms - self._flown_ms) / 1000.0
            failure = failure or self.monitor.failure(self._flight_ms / 1000.0) or (
                f"{gap:.2f} s of frames missed (a stall)"
                if gap > self.config.safety.stale_s else None)
        self._flown_ms = self._flight_ms
        event = self.supervisor.update(self.state, t_rx, answered_at=self._answered_at,
                                       extra=failure)
        if event:
            self._on_event(event)
        if not self.supervisor.engaged:
            self._release()
            self.link.named_value_float(self.state.vehicle_time_ms, "engaged", 0.0)
            if self.supervisor.waiting_for_pilot and not self._said_waiting \
                    and not self.supervisor.blockers(self.state, t_rx, self._answered_at):
                self._said_waiting = True
                self._announce("ready: waiting for the pilot to switch into mode "
                               f"{self.config.safety.engage_mode} (or the switch) to engage")
            return
        commands = self._commands()
        try:
            surfaces = self.controller.step(self._measurement(), commands)
        except NonFiniteError as exc:
            self._on_event(self.supervisor.update(self.state, t_rx, finite=False) or "")
            self.say(f"companion: {exc}")
            self._release()
            return
        self._last_override = self.channels.override_channels(surfaces)
        self.link.rc_override(self._last_override)
        self.monitor.sent(self._flight_ms / 1000.0, self._last_override)
        self._answered_at = time.monotonic()
        self._last_frame_ms = self.state.vehicle_time_ms
        latency = (self._answered_at - t_rx) * 1e6
        self.latency_us.append(latency)
        self._publish(latency, commands)

    def _on_event(self, event: str) -> None:
        if not event:
            return
        self._flew = self.flew
        if event == "ENGAGED":
            self.controller, self._spare = self._spare or self._new_controller(), None
            self.monitor.start(self._flight_ms / 1000.0)
            self._said_waiting = False
            if self._engaged_at_ms is None:
                self._engaged_at_ms = self._flight_ms
            self.ground = replace(self.ground, bank_rad=0.0, sideslip_rad=0.0,
                                  airspeed_mps=self.state.airspeed,
                                  altitude_m=self.state.alt_msl)
        else:
            self._release_left = RELEASE_FRAMES
            self._last_override = None
        self._announce(event)
        if self._spare is None and not self.supervisor.engaged:
            self._spare = self._new_controller()  # for the next engagement, built now

    def _release(self, frames: int | None = None) -> None:
        n = self._release_left if frames is None else frames
        for _ in range(n):
            self.link.rc_override(self.channels.override_channels(None))
        self._release_left = 0

    def _announce(self, text: str, severity: int = mavlink.MAV_SEVERITY_NOTICE) -> None:
        if len(self.events) >= MAX_EVENTS:
            del self.events[:len(self.events) // 2]
        self.events.append((self.vehicle_time(), text))
        self.link.statustext(f"companion: {text}", severity)
        self.say(f"[{self.vehicle_time():8.2f} s] companion: {text}")

    # --- inputs -------------------------------------------------------------------------

    def _measurement(self) -> Measurement:
        s = self.state
        return Measurement(roll=s.roll, pitch=s.pitch, p=s.p, q=s.q, r=s.r,
                           airspeed=s.airspeed, altitude=s.alt_msl, climb=s.climb,
                           alpha=s.alpha, beta=s.beta,
                           applied=self.channels.applied(s.servo_pwm))

    def schedule_time(self) -> float:
        """Seconds on the command schedule's clock."""
        if self.schedule_clock == "vehicle":
            return self.vehicle_time()
        return (self._flight_ms - (self._engaged_at_ms or 0)) / 1000.0

    def _commands(self) -> Commands:
        if self.schedule is not None:
            return self.schedule.at(self.schedule_time(), replace(
                self.ground, airspeed_mps=self.config.longitudinal.trim_airspeed_cas_mps,
                altitude_m=self.config.longitudinal.model.altitude_m))
        return self.ground

    def _ground_command(self, msg) -> None:
        if msg.target_system != self.link.sysid or msg.target_component not in (
                self.link.compid, 0):
            return
        lim = self.config.commands
        if msg.get_type() == "SET_ATTITUDE_TARGET":
            w, x, y, z = msg.q
            bank = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
            slip = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
            if not (abs(bank) <= math.radians(lim.max_bank_deg)
                    and abs(slip) <= math.radians(lim.max_sideslip_deg)):
                self._notice("refused", f"refused bank {math.degrees(bank):.0f} / sideslip "
                             f"{math.degrees(slip):.0f} deg", time.monotonic())
                return
            self.ground = replace(self.ground, bank_rad=bank, sideslip_rad=slip)
            return
        cmd, result = msg.command, mavlink.MAV_RESULT_DENIED
        if cmd == mavlink.MAV_CMD_DO_CHANGE_SPEED:
            speed = msg.param2
            if msg.param1 in (0, 1) and lim.min_airspeed_mps <= speed <= lim.max_airspeed_mps:
                self.ground = replace(self.ground, airspeed_mps=float(speed))
                result = mavlink.MAV_RESULT_ACCEPTED
        elif cmd == mavlink.MAV_CMD_DO_CHANGE_ALTITUDE:
            if lim.min_altitude_m <= msg.param1 <= lim.max_altitude_m:
                self.ground = replace(self.ground, altitude_m=float(msg.param1))
                result = mavlink.MAV_RESULT_ACCEPTED
        else:
            result = mavlink.MAV_RESULT_UNSUPPORTED
        self.link.command_ack(cmd, result, msg.get_srcSystem(), msg.get_srcComponent())

    # --- publishing ---------------------------------------------------------------------

    def _publish(self, latency_us: float, c: Commands) -> None:
        t_ms = self.state.vehicle_time_ms
        internals = self.controller.internals()
        link = self.link
        for name, (key, index) in PUBLISHED.items():
            value = internals.get(key)
            if value is None:
                continue
            v = float(value if index is None else np.asarray(value).ravel()[index])
            if math.isfinite(v):
                link.named_value_float(t_ms, name, v)
        for name, v in (("lat_phi_c", c.bank_rad), ("lat_bet_c", c.sideslip_rad),
                        ("lon_V_c", c.airspeed_mps), ("lon_h_c", c.altitude_m),
                        ("loop_us", latency_us), ("engaged", 1.0)):
            link.named_value_float(t_ms, name, float(v))
        W = internals.get("lat.W_hat")
        if W is not None:
            W = np.asarray(W)
            for j in range(W.shape[1]):
                link.debug_float_array(t_ms * 1000, "lat_W", j, W[:, j].tolist())
