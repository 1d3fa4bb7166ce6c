"""Touchdowns of the fake vehicle: a landing, or a crash that ends the flight.

A touchdown is the frame where the aircraft touches the ground (gear or structure) after a frame
in the air. It is a crash when the sink rate exceeds ``CRASH_SINK_MPS``: 10 ft/s, the upper bound
of the limit descent velocity a light aircraft's gear is designed for (14 CFR 23.473(d)); below
it, a landing (the flight goes on, as in SITL).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from plant_bridge.aircraft import AircraftState

CRASH_SINK_MPS = 10 * 0.3048


@dataclass(frozen=True)
class Touchdown:
    """One touchdown: the speed over the ground's frame (NED, m/s) and the sink rate."""

    speed_mps: float
    sink_mps: float

    @property
    def crashed(self) -> bool:
        return self.sink_mps > CRASH_SINK_MPS

    def text(self) -> str:
        """The STATUSTEXT (at most 50 characters)."""
        what = "Crashed" if self.crashed else "Landed"
        return f"{what} at {self.speed_mps:.1f} m/s, sink {self.sink_mps:.1f} m/s"


class GroundContact:
    """Watches each frame's state for a touchdown."""

    def __init__(self, initial: AircraftState) -> None:
        self._on_ground = initial.on_ground

    def update(self, s: AircraftState) -> Touchdown | None:
        touched = s.on_ground and not self._on_ground
        self._on_ground = s.on_ground
        if not touched:
            return None
        speed = math.sqrt(s.v_north_mps ** 2 + s.v_east_mps ** 2 + s.v_down_mps ** 2)
        return Touchdown(speed, s.v_down_mps)
