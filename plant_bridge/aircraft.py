"""What an aircraft plant offers the autopilot face: normalized commands in, state and truth out.

The autopilot face (MAVLink) and the built-in stabilizer only see this interface, so a JSBSim
aircraft and any other six-degree-of-freedom plant are interchangeable behind it.

Conventions (SI and radians inside):
- ``Controls``: absolute normalized commands, *not* offsets from trim. Surfaces are in [-1, 1]
  with the sign conventions of MAVLink/ArduPilot servo outputs: positive aileron rolls right,
  positive elevator pitches the nose *up*, positive rudder yaws the nose right; throttle in
  [0, 1]. The plant maps them to its own model's conventions.
- ``AircraftState``: what sensors of a real aircraft would measure (after the plant's sensor
  noise and bias), attitude as Euler angles (roll right, pitch up, yaw clockwise from north
  positive), body rates p, q, r, calibrated airspeed (what ArduPilot's VFR_HUD reports),
  altitude above mean sea level, NED velocity, angle of attack and sideslip, specific force in
  body axes, the surface positions actually reached (after actuator delay and rate limits), and
  whether it touches the ground.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol


class Controls(NamedTuple):
    """Absolute normalized commands (see module docstring for signs). A named tuple (built
    several times a frame)."""

    aileron: float = 0.0
    elevator: float = 0.0
    rudder: float = 0.0
    throttle: float = 0.0


class AircraftState(NamedTuple):
    """Measured state of the aircraft at sim time ``t_s``. Immutable; a named tuple (built
    every frame: faster than a frozen dataclass)."""

    t_s: float
    lat_deg: float
    lon_deg: float
    alt_msl_m: float
    alt_agl_m: float
    roll_rad: float
    pitch_rad: float
    yaw_rad: float
    p_rps: float
    q_rps: float
    r_rps: float
    airspeed_mps: float
    groundspeed_mps: float
    climb_mps: float
    v_north_mps: float
    v_east_mps: float
    v_down_mps: float
    alpha_rad: float
    beta_rad: float
    ax_mps2: float
    ay_mps2: float
    az_mps2: float
    surfaces: Controls
    on_ground: bool = False
    """Touching the ground (gear or structure)."""


@dataclass(frozen=True)
class FaultSpec:
    """One settable fault or uncertainty, exposed as an ArduPilot-style SIM_* parameter."""

    name: str
    default: float
    minimum: float
    maximum: float
    doc: str


class AircraftPlant(Protocol):
    """A six-degree-of-freedom aircraft behind the autopilot face."""

    dt_s: float
    """Integration step."""

    trim: Controls
    """The absolute commands that hold the trimmed flight condition."""

    def set_controls(self, controls: Controls) -> None:
        """Command the surfaces and throttle (held until the next call)."""

    def step(self, n: int = 1) -> None:
        """Advance ``n`` integration steps."""

    def state(self) -> AircraftState:
        """The current measured state."""

    def faults(self) -> dict[str, FaultSpec]:
        """Every fault this plant supports, by parameter name."""

    def set_fault(self, name: str, value: float) -> None:
        """Set one fault now; unknown names and out-of-range values raise ValueError."""

    def truth(self) -> dict[str, float]:
        """True values a review compares estimates with: faults in force, wind, true state."""
