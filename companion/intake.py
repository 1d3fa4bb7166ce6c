"""Telemetry into the vehicle's state: through the gate (``companion.gate``), on the vehicle's
clock (the flight time, continued across restarts), counted for the stream rates
(``companion.streams``)."""

from __future__ import annotations

import time
from collections.abc import Callable

from .actuators import ChannelMap
from .controller_config import ControllerConfig
from .core import Measurement
from .gate import PitchModel, SampleGate
from .streams import RC_CHANNELS_HZ, STREAMS, LinkLoss, StreamRates
from .supervisor import REQUIRED_SOURCES
from .telemetry import VehicleState


class Intake:
    """The vehicle's state as the gated telemetry tells it."""

    def __init__(self, config: ControllerConfig) -> None:
        lat = config.lateral
        self.state = VehicleState()
        lon = config.longitudinal
        self.gate = SampleGate(lat.A_p, lat.B_p, config.trim.aileron, config.trim.rudder,
                               PitchModel.from_design(lon.model, lon.trim_airspeed_cas_mps))
        also = {name: config.rate_hz for name in STREAMS if name not in REQUIRED_SOURCES}
        self.rates = StreamRates({name: config.rate_hz for name in REQUIRED_SOURCES},
                                 {**also, "RC_CHANNELS": RC_CHANNELS_HZ})
        self.loss = LinkLoss()
        self._lost_before = 0
        self.flight_ms = 0  # vehicle time, continued across restarts
        self.clock_events = 0  # confirmed restarts and jumps of the vehicle clock
        self.answered_ms: int | None = None  # the last frame we answered

    def attitude(self, msg, t_rx: float, applied: tuple[float, ...]):
        """One ATTITUDE, ``applied`` the reported (aileron, rudder, throttle, elevator):
        ("frame" | "repeat" | "rejected" | "clock", verdict). "clock": a confirmed restart or
        jump, not folded in: the caller hands back, then ``new_clock``."""
        s = self.state
        self._see(msg)
        received = s.received
        air = (s.airspeed, s.alpha) if "VFR_HUD" in received and "AOA_SSA" in received \
            else None
        verdict = self.gate.attitude(msg, s.beta, applied, air)
        if verdict.repeat:
            # a vehicle repeating a frame we did not answer is waiting for that answer
            if self.answered_ms is None or msg.time_boot_ms > self.answered_ms:
                s.update(msg, t_rx)
                return "frame", verdict
            return "repeat", verdict
        if verdict.clock_event:
            return "clock", verdict
        if verdict.clock_ok:
            self.flight_ms = (self.flight_ms + msg.time_boot_ms - s.vehicle_time_ms
                              if "ATTITUDE" in s.received_vehicle_ms or self.clock_events
                              else msg.time_boot_ms)
        if not verdict.ok:
            if verdict.clock_ok:
                s.vehicle_time_ms = msg.time_boot_ms
            return "rejected", verdict
        return self._fold(msg, t_rx), verdict

    def new_clock(self, msg, t_rx: float) -> str:
        """Start over on the vehicle's new clock with ``msg`` (its first accepted frame)."""
        self.clock_events += 1
        self.state = VehicleState(armed=self.state.armed, custom_mode=self.state.custom_mode)
        self.rates.reset()
        self.loss = LinkLoss()
        self.answered_ms = None
        return self._fold(msg, t_rx)

    def _see(self, msg) -> None:
        """Count the datagrams lost before ``msg``; its arrival is recorded with the count
        before it, so that a loss shows in the gap it caused even when the message after the
        lost one is stamped early (a lost ATTITUDE leaves the frame's other messages on the
        previous frame's time)."""
        self._lost_before = self.loss.lost
        self.loss.seen(msg.get_seq())

    def _fold(self, msg, t_rx: float) -> str:
        self.state.update(msg, t_rx)
        self.rates.arrived("ATTITUDE", self.state.vehicle_time_ms / 1000.0, self._lost_before)
        return "frame"

    def other(self, msg, t_rx: float) -> tuple[str | None, str]:
        """Any other message: (the source it updated or None, the gate's reason if rejected)."""
        kind = msg.get_type()
        self._see(msg)
        if kind in ("VFR_HUD", "AOA_SSA"):
            verdict = self.gate.air_data(kind, msg, self.state.vehicle_time_ms)
            if not verdict.ok:
                return None, verdict.reason
        source = self.state.update(msg, t_rx)
        if source is not None:
            self.rates.arrived(source, self.state.vehicle_time_ms / 1000.0, self._lost_before)
        return source, ""

    def enforce_rates(self, link, flight_s: float, engaged: bool,
                      notice: Callable[[str, str, float], None]) -> str | None:
        """Ask again for the streams below their rate (each said through ``notice``); the
        reason not to fly, if any (``streams.StreamRates.enforce``)."""
        asked, failure = self.rates.enforce(link, flight_s, engaged)
        for text in asked:
            notice(text.split()[0], text, time.monotonic())
        return failure

    def measurement(self, channels: ChannelMap) -> Measurement:
        """What the laws fly on: the state, and the input the servos report applied."""
        s = self.state
        return Measurement(roll=s.roll, pitch=s.pitch, p=s.p, q=s.q, r=s.r,
                           airspeed=s.airspeed, altitude=s.alt_msl, climb=s.climb,
                           alpha=s.alpha, beta=s.beta, applied=channels.applied(s.servo_pwm))
