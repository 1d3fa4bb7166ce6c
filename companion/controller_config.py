"""The controller file: everything the companion flies with, in one TOML file checked on load.

``mission design`` writes it from the airframe (trim, linear models, gains, reference models,
basis, limits); a person may edit it. Layout (tables and their keys are the dataclass fields
below, nested dataclasses as sub-tables)::

    aircraft = "c172p"
    rate_hz = 50.0
    [trim]            absolute normalized commands holding trim (ArduPilot signs)
    [surfaces.*]      per surface: minimum, maximum (absolute), rate_per_s (0: none)
    [actuators]       input_delay_s: the servo path's transport delay, s, or "auto"
    [safety]          engage mode, staleness, envelope, pilot switch (companion.supervisor)
    [commands]        what the companion accepts from the ground
    [lateral]         companion.lateral.LateralDesign
    [longitudinal]    model (energy.params.AirframeModel) and params (ControllerParams)
    [[delay_bands]], [margins]   gains per delay band, delay margins (companion.gain_bands)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

from .actuators import SurfaceLimit
from .airdata import calibrated_from_true
from .config import ConfigError, Table, load_toml
from .control.energy.params import AirframeModel, ControllerParams
from .dataclass_toml import dumps, from_table, to_table
from .gain_bands import DelayDesign, delay_tables, read_delay_design
from .input_delay import AUTO, check_delay
from .lateral import LateralDesign
from .supervisor import SafetyLimits


@dataclass(frozen=True)
class Trim:
    """Absolute normalized commands holding trim: surfaces in -1..1, throttle in 0..1."""

    aileron: float = 0.0
    elevator: float = 0.0
    rudder: float = 0.0
    throttle: float = 0.5

    def __post_init__(self) -> None:
        for name in ("aileron", "elevator", "rudder"):
            if not -1.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in -1..1, got {getattr(self, name)}")
        if not 0.0 <= self.throttle <= 1.0:
            raise ValueError(f"throttle must be in 0..1, got {self.throttle}")


@dataclass(frozen=True)
class Surfaces:
    aileron: SurfaceLimit = SurfaceLimit(-1.0, 1.0)
    elevator: SurfaceLimit = SurfaceLimit(-1.0, 1.0)
    rudder: SurfaceLimit = SurfaceLimit(-1.0, 1.0)
    throttle: SurfaceLimit = SurfaceLimit(0.0, 1.0)


@dataclass(frozen=True)
class Actuators:
    """The actuator path between the servo command the autopilot reports and the plant.

    ``input_delay_s``: its transport delay; the companion delays its record of the applied
    input by it before the laws and the energy controller see it (``companion.input_delay``).
    "auto" (the default): the delay identified in flight (``companion.actuator_delay``), 0
    until that estimate is ready; a number of seconds fixes it (0 takes the reported command
    as applied)."""

    input_delay_s: float | str = AUTO

    def __post_init__(self) -> None:
        object.__setattr__(self, "input_delay_s", check_delay(self.input_delay_s,
                                                               "input_delay_s"))

    @property
    def auto(self) -> bool:
        """The delay follows the loop's estimate."""
        return self.input_delay_s == AUTO


@dataclass(frozen=True)
class CommandLimits:
    """Bounds on commands from the ground (SET_ATTITUDE_TARGET, DO_CHANGE_SPEED/ALTITUDE)."""

    max_bank_deg: float = 45.0
    max_sideslip_deg: float = 5.0
    min_airspeed_mps: float = 25.0
    max_airspeed_mps: float = 70.0
    min_altitude_m: float = 100.0
    max_altitude_m: float = 4000.0

    def __post_init__(self) -> None:
        for name in ("max_bank_deg", "max_sideslip_deg"):
            if not 0 < getattr(self, name) < 90:
                raise ValueError(f"{name} must be in (0, 90)")
        if not 0 < self.min_airspeed_mps < self.max_airspeed_mps:
            raise ValueError("need 0 < min_airspeed_mps < max_airspeed_mps")
        if not self.min_altitude_m < self.max_altitude_m:
            raise ValueError("need min_altitude_m < max_altitude_m")


@dataclass(frozen=True)
class LongitudinalDesign:
    """The chapter 6 design: ``model.airspeed_mps`` is the *true* airspeed at trim (the
    energies of Eq 6.14 are made of it; ``companion.airdata``)."""

    model: AirframeModel
    params: ControllerParams = field(default_factory=ControllerParams)

    @cached_property
    def trim_airspeed_cas_mps(self) -> float:
        """The trim airspeed as the autopilot reports and the ground commands it: calibrated."""
        return calibrated_from_true(self.model.airspeed_mps, self.model.altitude_m)


@dataclass(frozen=True)
class ControllerConfig:
    aircraft: str
    lateral: LateralDesign
    longitudinal: LongitudinalDesign
    rate_hz: float = 50.0
    trim: Trim = Trim()
    surfaces: Surfaces = Surfaces()
    actuators: Actuators = Actuators()
    safety: SafetyLimits = SafetyLimits()
    commands: CommandLimits = CommandLimits()
    delay_design: DelayDesign = field(default_factory=DelayDesign)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and 1.0 <= self.rate_hz <= 400.0):
            raise ValueError(f"rate_hz must be in 1..400, got {self.rate_hz}")
        if not math.isclose(self.lateral.dt, 1.0 / self.rate_hz, rel_tol=1e-6):
            raise ValueError(f"lateral.dt ({self.lateral.dt}) must be 1/rate_hz")
        if not math.isclose(self.longitudinal.params.dt, 1.0 / self.rate_hz, rel_tol=1e-6):
            raise ValueError("longitudinal.params.dt must be 1/rate_hz")
        envelope_deg = math.degrees(self.safety.max_bank_rad)
        if self.commands.max_bank_deg > envelope_deg:
            raise ValueError(f"commands.max_bank_deg ({self.commands.max_bank_deg:g}) must not "
                             f"exceed the bank envelope safety.max_bank_rad ({envelope_deg:g} "
                             f"deg)")

    def with_law(self, law: str) -> ControllerConfig:
        """The same design flown with another lateral law."""
        return replace(self, lateral=replace(self.lateral, law=law))


def load_controller(path: str | Path) -> ControllerConfig:
    """Read and check a controller file; ConfigError (one line) on anything wrong."""
    data = load_toml(path)
    delay = {k: data.pop(k) for k in ("delay_bands", "margins") if k in data}
    config = from_table(ControllerConfig, Table(data, path))
    return replace(config, delay_design=read_delay_design(delay, path, config.lateral.gains))


def save_controller(config: ControllerConfig, path: str | Path, header: str = "") -> None:
    doc = to_table(config)
    doc.pop("delay_design")
    doc.update(delay_tables(config.delay_design, config.lateral.gains))
    text = dumps(doc)
    comment = "".join(f"# {line}\n" for line in header.splitlines())
    Path(path).write_text(comment + text)


__all__ = ["ConfigError", "ControllerConfig", "LongitudinalDesign", "Trim", "Surfaces",
           "Actuators", "CommandLimits", "load_controller", "save_controller"]
