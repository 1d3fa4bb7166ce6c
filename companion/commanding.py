"""What the companion flies to: the command schedule (``companion.schedule``) or, without one,
the ground station's commands (``companion.ground``), starting from the trim airspeed and
altitude and, at each engagement, from where the aircraft is."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

from .controller_config import ControllerConfig
from .core import Commands
from .ground import ground_command
from .schedule import CommandSchedule
from .telemetry import VehicleState

SCHEDULE_CLOCKS = ("engaged", "vehicle")
"""``engaged``: the schedule's t = 0 is the first engagement; ``vehicle``: the vehicle's
clock."""


class Commanding:
    """The commands of each frame."""

    def __init__(self, config: ControllerConfig, schedule: CommandSchedule | None,
                 clock: str = "engaged") -> None:
        if clock not in SCHEDULE_CLOCKS:
            raise ValueError(f"schedule clock must be one of {SCHEDULE_CLOCKS}")
        self.config = config
        self.schedule = schedule
        self.clock = clock
        self.ground = Commands(airspeed_mps=config.longitudinal.trim_airspeed_cas_mps,
                               altitude_m=config.longitudinal.model.altitude_m)
        self.engaged_at_ms: int | None = None  # flight time of the first engagement

    def engaged(self, flight_ms: int, state: VehicleState) -> None:
        """An engagement: the ground's commands start wings level where the aircraft is."""
        if self.engaged_at_ms is None:
            self.engaged_at_ms = flight_ms
        self.ground = replace(self.ground, bank_rad=0.0, sideslip_rad=0.0,
                              airspeed_mps=state.airspeed, altitude_m=state.alt_msl)

    def schedule_time(self, flight_ms: int, vehicle_s: float) -> float:
        """Seconds on the command schedule's clock."""
        if self.clock == "vehicle":
            return vehicle_s
        return (flight_ms - (self.engaged_at_ms or 0)) / 1000.0

    def at(self, flight_ms: int, vehicle_s: float) -> Commands:
        """The commands in force now."""
        if self.schedule is not None:
            lon = self.config.longitudinal
            return self.schedule.at(self.schedule_time(flight_ms, vehicle_s), replace(
                self.ground, airspeed_mps=lon.trim_airspeed_cas_mps,
                altitude_m=lon.model.altitude_m))
        return self.ground

    def command(self, msg) -> tuple[int | None, str | None]:
        """A ground station's COMMAND_LONG or SET_ATTITUDE_TARGET addressed to us: the
        MAV_RESULT to acknowledge it with (None: no answer) and the refusal to say, if any."""
        self.ground, result, refusal = ground_command(msg, self.ground, self.config.commands)
        return result, refusal

    def answer(self, msg, link, notice: Callable[[str, str, float], object]) -> None:
        """Take ``msg`` if it is addressed to ``link``'s system and component (or all
        components): say its refusal by ``notice``, acknowledge it with COMMAND_ACK."""
        if msg.target_system != link.sysid or msg.target_component not in (link.compid, 0):
            return
        result, refusal = self.command(msg)
        if refusal:
            notice("refused", refusal, time.monotonic())
        if result is not None:
            link.command_ack(msg.command, result, msg.get_srcSystem(), msg.get_srcComponent())
