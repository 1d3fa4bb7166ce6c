"""The companion's loop: telemetry in, one control frame per ATTITUDE, overrides out.

At connect: wait for the vehicle's heartbeat (``companion.link``: the expected autopilot, and
say which), read SYSID_MYGCS, RC_OVERRIDE_TIME, RCMAP_*, RCn_* and SERVOn_* (a SYSID_MYGCS
different from our sysid is said loudly: ArduPilot would ignore every override), and request
the streams the loops need with SET_MESSAGE_INTERVAL.

Each ATTITUDE from the vehicle is one frame: every sample passes the gate first
(``companion.gate``: a rejected one is not folded in; engaged, the last override is held and
the law not stepped; ``MAX_CONSECUTIVE`` in a row disengage). Every frame steps the law, in
the vehicle's order (frames bunched by a router or jitter, up to ``BUNCH_FRAMES`` before a
read's newest, are stepped each at its own time; an older backlog is folded only); of the
frames a read brings only the newest's override is sent, and a frame computed while a newer
one waits is not sent either (counted), though never two in a row. A frame not sent, or
held, is still engaged: our last override is in force. Engaged, a frame more than ``stale_s`` of
vehicle time after the last override sent (the companion stalled while the vehicle flew on)
disengages. The supervisor decides whether we fly; engaged,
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

Published every frame (NAMED_VALUE_FLOAT, names of at most 10 characters; see
``companion.publish.PUBLISHED``)
and weight vectors as DEBUG_FLOAT_ARRAY, so that one tlog holds the flight and the controller.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from . import frame_gc
from . import link as mavlink_link
from .actuators import ChannelMap
from .announce import Announcer
from .commanding import Commanding
from .control.validation import NonFiniteError
from .controller_config import ControllerConfig
from .core import Commands, FlightController, Measurement
from .delay_estimate import DelayEstimate
from .gate import MAX_CONSECUTIVE
from .intake import Intake
from .loop_delay import LoopDelay
from .margin_gate import MarginGate
from .obedience import OverrideMonitor
from .publish import publish
from .schedule import CommandSchedule
from .streams import read_vehicle
from .supervisor import Supervisor, limit_ranges
from .telemetry import VehicleState

mavlink = mavlink_link.mavlink

RELEASE_FRAMES = 3
BUNCH_FRAMES = 2
"""Frames older than a read's newest that are still stepped (jitter and routers bunch one or
two); a longer backlog (the companion fell behind) is folded only, as stepping it would put
it further behind."""


class Companion:
    """Connects, then flies frame by frame until stopped."""

    def __init__(self, link: mavlink_link.Link, config: ControllerConfig, *,
                 schedule: CommandSchedule | None = None, longitudinal: bool = True,
                 say: Callable[[str], None] = print, engage_now: bool = False,
                 schedule_clock: str = "engaged", lockstep: bool = False) -> None:
        """``lockstep``: the vehicle is a simulator whose clock waits for our answers
        (``companion.supervisor``)."""
        self.commanding = Commanding(config, schedule, schedule_clock)
        self.link = link
        self.config = config
        self.longitudinal = longitudinal
        self.say = say
        self.intake = Intake(config)
        self.supervisor = Supervisor(config.safety, engage_now=engage_now, lockstep=lockstep,
                                     surface_ranges=limit_ranges(config, longitudinal))
        self.controller: FlightController | None = None
        self.channels = ChannelMap.from_params({})
        self.monitor = OverrideMonitor(self.channels)
        self.announcer = Announcer(link, say, self.vehicle_time)
        self._flew = False
        self.dropped_frames = 0
        self._last_override: list[int] | None = None
        self._sent_ms = 0  # flight time of the frame of the last override sent
        self._skipped = False  # the last frame flown was not sent: a newer one waited
        self._said_waiting = False
        self.frames = 0
        self.latency_us: list[float] = []
        self._release_left = 0
        self._stop = False
        self._answered_at = -math.inf
        self._spare = new_controller(self)
        self.delay_meter = LoopDelay(config, lockstep=lockstep, link=link)
        self.margin_gate = MarginGate(config, longitudinal)

    @property
    def delay(self) -> DelayEstimate:
        """The loop's delay in force (``companion.loop_delay.LoopDelay.in_force``)."""
        return self.delay_meter.in_force

    def connect(self, timeout_s: float = 30.0) -> dict[str, float]:
        """Wait for the vehicle (a stop request ends the wait), read its parameters and ask
        for the streams."""
        link = self.link
        link.stopped = lambda: self._stop
        link.wait_vehicle(timeout_s)
        self.announcer.announce(f"locked onto {link.vehicle_text()}", mavlink.MAV_SEVERITY_INFO)
        return self._setup(min(10.0, timeout_s))

    def _setup(self, timeout_s: float) -> dict[str, float]:
        params, warnings = read_vehicle(self.link, self.config.rate_hz, timeout_s)
        for text, severity in warnings:
            self.announcer.announce(text, severity)
        self.channels = ChannelMap.from_params(params)
        self._flew = self.flew
        self.monitor = OverrideMonitor(self.channels)
        return params

    @property
    def state(self) -> VehicleState:
        return self.intake.state

    @property
    def flight_s(self) -> float:
        """Vehicle time in seconds, continued across restarts."""
        return self.intake.flight_ms / 1000.0

    @property
    def flew(self) -> bool:
        """True once the vehicle has followed one of our overrides."""
        return self._flew or self.monitor.followed

    def request_stop(self) -> None:  # safe from a signal handler: ends the next iteration
        self._stop = True

    def run(self, duration_s: float | None = None) -> None:
        """Fly until stopped or until the vehicle time (continued across restarts) reaches
        ``duration_s``."""
        link = self.link
        frame_gc.start()
        link.log_at_safe_points = True
        try:
            while not self._stop:
                link.heartbeat_if_due()
                messages = link.poll(0.02)
                now = time.monotonic()
                first, last, repeated = _flown_span(messages, link.from_vehicle)
                framed = False
                for i, msg in enumerate(messages):
                    # a frame at each ATTITUDE, with what was folded in before it: the same
                    # data whatever the batching of the reads (lockstep runs repeat exactly);
                    # a read's older ATTITUDEs beyond BUNCH_FRAMES are a backlog, folded only
                    if i in repeated:  # the same frame again later in this read
                        continue
                    verdict = self._receive(msg, now)
                    if verdict is None:
                        continue
                    if i < first:
                        self.dropped_frames += verdict == "frame"
                    elif verdict == "frame":
                        self._frame(getattr(msg, "t_rx", now), send=i == last,
                                    t_arrival=getattr(msg, "t_arrival", None))
                        framed = True
                    elif verdict == "rejected":
                        self._hold(now, send=i == last)
                        framed = True
                if not framed and self.supervisor.engaged:
                    self._check_only(now)
                link.flush_log_if_due()
                frame_gc.safe_point()
                if duration_s is not None and self.flight_s >= duration_s:
                    break
        finally:
            link.log_at_safe_points = False
            frame_gc.stop()
            event = self.supervisor.stop()
            if event:
                self.announcer.announce(event)
            self._release(RELEASE_FRAMES)

    def vehicle_time(self) -> float:  # seconds (ATTITUDE.time_boot_ms), as the plant's faults
        return self.state.vehicle_time_ms / 1000.0

    def _receive(self, msg, now: float) -> str | None:
        """Fold one message in. For an ATTITUDE: "frame" (a new frame to fly), "rejected"
        (implausible: hold) or "repeat" (a frame already answered)."""
        kind = msg.get_type()
        if kind in ("COMMAND_LONG", "SET_ATTITUDE_TARGET"):
            self.commanding.answer(msg, self.link, self.announcer.notice)
            return None
        if not self.link.from_vehicle(msg):
            return None
        t_rx = getattr(msg, "t_rx", now)
        if kind == "ATTITUDE":
            applied = self.channels.applied(self.state.servo_pwm)
            verdict, v = self.intake.attitude(msg, t_rx, tuple(applied[s] for s in (
                "aileron", "rudder", "throttle", "elevator")))
            if verdict == "clock":
                self._clock_event(v.clock_event, msg)
                return self.intake.new_clock(msg, t_rx)
            if verdict == "rejected":
                self.announcer.notice("rejected", f"rejected {v.reason}", t_rx)
            elif verdict == "frame":
                self.delay_meter.message(msg, t_rx, self.channels)
            return verdict
        source, rejected = self.intake.other(msg, t_rx)
        if source is not None or kind == "TIMESYNC":
            self.delay_meter.message(msg, t_rx, self.channels)
        if rejected:
            self.announcer.notice("rejected", f"rejected {rejected}", now)
        elif self.supervisor.engaged and source == "SERVO_OUTPUT_RAW":
            self.monitor.servo(self.flight_s, self.state.servo_pwm)
        elif self.supervisor.engaged and source == "RC_CHANNELS":
            self.monitor.rc_channels(self.flight_s, self.state.rc_pwm)
        return None

    def _clock_event(self, event: str, msg) -> None:
        """A confirmed restart or jump of the vehicle's clock: hand back, ask for parameters
        and streams again, and wait for the pilot."""
        old = self.state.vehicle_time_ms
        reason = (f"vehicle restarted (clock {old} -> {msg.time_boot_ms} ms)"
                  if event == "restart" else
                  f"vehicle clock jumped {old} -> {msg.time_boot_ms} ms")
        self.supervisor.require_act()
        if self.supervisor.engaged:
            self._on_event(self.supervisor.update(self.state, time.monotonic(), extra=reason))
            self._release()
        else:
            self.announcer.announce(reason, mavlink.MAV_SEVERITY_WARNING)
        self._answered_at = -math.inf
        self._setup(2.0)

    def _hold(self, now: float, send: bool = True) -> None:
        """An implausible frame: the law is not stepped; engaged, the last override holds
        (sent again if no newer frame waits: it answers a lockstep vehicle) unless it is
        stale_s old on the vehicle's clock; too many in a row, or a stale hold, disengage."""
        if not self.supervisor.engaged:
            return
        gate, age = self.intake.gate, self._override_age()
        if gate.consecutive >= MAX_CONSECUTIVE or age > self.config.safety.stale_s:
            self._on_event(self.supervisor.update(self.state, now, extra=(
                f"{gate.consecutive} implausible samples in a row (last: {gate.last_reason})"
                if gate.consecutive >= MAX_CONSECUTIVE else
                f"no plausible frame for {age:.2f} s (a stall?)")))
            self._release()
        elif self._last_override is not None:
            if send:
                self.link.rc_override(self._last_override)
                self._answered_at = time.monotonic()
            self._publish(None, self._commands())  # our override in force: engaged

    def _check_only(self, now: float) -> None:
        """Between frames: notice stale telemetry, and release at once (no frame may come)."""
        event = self.supervisor.update(self.state, now, answered_at=self._answered_at)
        if event:
            self._on_event(event)
            self._release()

    def _override_age(self) -> float:
        """Vehicle seconds since the frame of the last override we sent."""
        return (self.intake.flight_ms - self._sent_ms) / 1000.0

    def _frame(self, t_rx: float, send: bool = True, t_arrival: float | None = None) -> None:
        """Fly one frame: the law is stepped on every frame, in the vehicle's order, so that
        it runs on the vehicle's time whatever the batching; the override goes out only if no
        newer frame waits (``send`` false: a newer one came in the same read). A frame not
        sent is still engaged (published so): our last override is in force and younger than
        stale_s, else this frame hands back as a stall. ``t_arrival``: the ATTITUDE's datagram's
        arrival (the kernel's stamp), if known: its latency goes beside the receipt's."""
        self.frames += 1
        failure = self.intake.enforce_rates(self.link, self.flight_s, self.supervisor.engaged,
                                            self.announcer.notice)
        if self.supervisor.engaged:
            gap = self._override_age()
            stalled = f"{gap:.2f} s of frames missed (a stall)" \
                if gap > self.config.safety.stale_s else None
            failure = stalled or failure or self.monitor.failure(self.flight_s)
        failure = self.margin_gate.update(
            self.delay, self._spare or self.controller, self.supervisor.engaged,
            self.announcer.announce) or self.delay_meter.refusal or failure
        event = self.supervisor.update(self.state, t_rx, answered_at=self._answered_at,
                                       extra=failure)
        if event:
            self._on_event(event)
        if not self.supervisor.engaged:
            self._release()
            self.link.internals(self.state.vehicle_time_ms, [(b"engaged", 0.0)])
            self.delay_meter.frame(self.link, self.state.vehicle_time_ms, None,
                                   self.announcer.announce)
            if self.supervisor.waiting_for_pilot and not self._said_waiting \
                    and not self.supervisor.blockers(self.state, t_rx, self._answered_at):
                self._said_waiting = True
                self.announcer.announce("ready: waiting for the pilot to switch into mode "
                               f"{self.config.safety.engage_mode} (or the switch) to engage")
            return
        commands = self._commands()
        try:
            surfaces = self.controller.step(self.intake.measurement(self.channels), commands)
        except NonFiniteError as exc:
            self._on_event(self.supervisor.update(self.state, t_rx, finite=False) or "")
            self.say(f"companion: {exc}")
            self._release()
            return
        self.supervisor.saturation.observe(self.flight_s, surfaces)
        if not send or (not self._skipped
                        and self.link.newer_frame_waiting(self.state.vehicle_time_ms)):
            self.dropped_frames += 1  # a newer frame is there: fly it instead
            self._skipped = send  # but never twice in a row: a slow loop would never send
            self._publish(None, commands)
            return
        self._skipped = False
        self._last_override = self.channels.override_channels(surfaces)
        self.link.rc_override(self._last_override)
        self.monitor.sent(self.flight_s, self._last_override)
        self._answered_at = time.monotonic()
        self._sent_ms = self.intake.flight_ms
        self.delay_meter.sent(self._answered_at, self._last_override, self.channels)
        self.intake.answered_ms = self.state.vehicle_time_ms
        latency = (self._answered_at - t_rx) * 1e6
        self.latency_us.append(latency)
        from_arrival = None if t_arrival is None else (self._answered_at - t_arrival) * 1e6
        self._publish(latency, commands, from_arrival)
        self.delay_meter.frame(self.link, self.state.vehicle_time_ms,
                               self.controller.applied_delay, self.announcer.announce)

    def _on_event(self, event: str) -> None:
        if not event:
            return
        self._flew = self.flew
        if event == "ENGAGED":
            self.controller, self._spare = self._spare or new_controller(self), None
            self.monitor.start(self.flight_s)
            self._said_waiting = False
            self._sent_ms = self.intake.flight_ms
            self.commanding.engaged(self.intake.flight_ms, self.state)
        else:
            self._release_left = RELEASE_FRAMES
            self._last_override = None
        self.announcer.announce(event)
        if self._spare is None and not self.supervisor.engaged:
            self._spare = new_controller(self)  # for the next engagement, built now

    def _release(self, frames: int | None = None) -> None:
        n = self._release_left if frames is None else frames
        for _ in range(n):
            self.link.rc_override(self.channels.override_channels(None))
        self._release_left = 0

    def _commands(self) -> Commands:
        return self.commanding.at(self.intake.flight_ms, self.vehicle_time())

    def _publish(self, latency_us: float | None, c: Commands,
                 arrival_us: float | None = None) -> None:
        publish(self.link, self.state.vehicle_time_ms, self.controller.internals(), c,
                latency_us, arrival_us)


def _flown_span(messages: list, from_vehicle: Callable[[object], bool]
                ) -> tuple[int, int, set[int]]:
    """Indices of the first ATTITUDE of a read that is stepped (-1: all), of its newest (-1:
    none), and of the ATTITUDEs the vehicle re-sent later in the same read (a lockstep
    vehicle holding at a frame re-sends it: one step per frame, however many copies a read
    brings)."""
    frames = [i for i, m in enumerate(messages)
              if m.get_type() == "ATTITUDE" and from_vehicle(m)]
    repeated = {i for i, j in zip(frames, frames[1:], strict=False)
                if messages[i].time_boot_ms == messages[j].time_boot_ms}
    frames = [i for i in frames if i not in repeated]
    last = frames[-1] if frames else -1
    return (frames[-1 - BUNCH_FRAMES] if len(frames) > BUNCH_FRAMES else -1), last, repeated


def new_controller(companion: Companion) -> FlightController:
    """A fresh controller, built (and its first step's one-off costs paid on a throwaway
    twin) while not flying, so that an engagement frame costs no more than any other."""
    config, longitudinal = companion.config, companion.longitudinal
    warm = FlightController(config, longitudinal=longitudinal)
    t = config.trim
    model = config.longitudinal.model
    warm.step(Measurement(roll=0.0, pitch=model.theta_rad, p=0.0, q=0.0, r=0.0,
                          airspeed=config.longitudinal.trim_airspeed_cas_mps,
                          altitude=model.altitude_m, climb=0.0, alpha=model.alpha_rad,
                          beta=0.0, applied={"aileron": t.aileron, "elevator": t.elevator,
                                             "rudder": t.rudder, "throttle": t.throttle}),
              companion.commanding.ground)
    warm.internals()
    return FlightController(config, longitudinal=longitudinal)
