"""The faults of :mod:`plant_bridge.faults` written into a JSBSim model: effectiveness loss,
added moments and forces, mass and CG change, wind and turbulence (the actuator delay and rate
limit and the sensor faults are applied by the aircraft itself, per step)."""

from __future__ import annotations

import math
from collections.abc import Callable

import jsbsim

from plant_bridge.faults import (
    EFFECTIVENESS_PROPERTY,
    FAULTS,
    FORCE_FAULTS,
    FORCE_MAGNITUDE_PROPERTY,
    MOMENT_FAULTS,
    MOMENT_MAGNITUDE_PROPERTY,
    SURFACE_LOSS_FAULTS,
    InstrumentedModel,
    check_fault,
)

FT = 0.3048
KT = 1852.0 / 3600.0
LBF = 4.4482216152605
LBF_FT = LBF * FT
LB = 0.45359237
SLUG = LB * 9.80665 / FT
INCH = 0.0254

_TURB_MILSPEC = 3
"""``atmosphere/turb-type`` of JSBSim's MIL-F-8785C Dryden model (ttMilspec; checked: with type 3
and severity 0 the air is still, type 2 (Culp) is not)."""
_TURB_WIND20_KT = {0: 0.0, 1: 15.0, 2: 15.0, 3: 15.0, 4: 30.0, 5: 30.0, 6: 45.0, 7: 45.0}
"""Wind at 20 ft AGL per severity index: JSBSim's reference pairs are 3 light / 15 kt,
4 moderate / 30 kt, 6 severe / 45 kt (FGWinds.h, after MIL-F-8785C figures 7 and 9)."""


class JsbsimFaults:
    """Every fault's value, and the JSBSim properties each one sets (``write`` sets an existing
    property). Built after the trim: the reference mass and CG are the trimmed model's."""

    def __init__(self, fdm: jsbsim.FGFDMExec, model: InstrumentedModel, aircraft: str,
                 write: Callable[[str, float], None]) -> None:
        self.model = model
        self.aircraft = aircraft
        self._write = write
        self.values: dict[str, float] = {n: s.default for n, s in FAULTS.items()}
        self.mass_ref_kg = fdm["inertia/mass-slugs"] * SLUG
        self.cg_ref_in = tuple(fdm[f"inertia/cg-{a}-in"] for a in "xyz")
        for index in model.point_mass_index.values():
            for axis, value in zip("XYZ", self.cg_ref_in, strict=True):
                fdm[f"inertia/pointmass-location-{axis}-inches[{index}]"] = value
        for axis in FORCE_FAULTS.values():
            for coord, value in zip("xyz", self.cg_ref_in, strict=True):
                fdm[f"external_reactions/fault-force-{axis}/location-{coord}-in"] = value

    def set(self, name: str, value: float) -> float:
        """Set one fault now; the checked value (``ValueError`` for a bad name or value)."""
        value = check_fault(name, value)
        write = self._write
        if name in SURFACE_LOSS_FAULTS:
            surface = SURFACE_LOSS_FAULTS[name]
            if value and surface not in self.model.surfaces_with_loss():
                raise ValueError(f"{name}: aircraft {self.aircraft!r} has no aerodynamic "
                                 f"function of the {surface} deflection to scale")
            write(EFFECTIVENESS_PROPERTY.format(surface=surface), 1.0 - value)
        elif name in MOMENT_FAULTS:
            write(MOMENT_MAGNITUDE_PROPERTY.format(axis=MOMENT_FAULTS[name]), value / LBF_FT)
        elif name in FORCE_FAULTS:
            write(FORCE_MAGNITUDE_PROPERTY.format(axis=FORCE_FAULTS[name]), value / LBF)
        self.values[name] = value
        if name in ("SIM_MASS_ADD", "SIM_CG_X"):
            self._apply_mass()
        elif name in ("SIM_WIND_SPD", "SIM_WIND_DIR"):
            speed = self.values["SIM_WIND_SPD"]
            from_rad = math.radians(self.values["SIM_WIND_DIR"])
            write("atmosphere/wind-north-fps", -speed * math.cos(from_rad) / FT)
            write("atmosphere/wind-east-fps", -speed * math.sin(from_rad) / FT)
            write("atmosphere/wind-down-fps", 0.0)
        elif name == "SIM_TURB":
            severity = round(value)
            write("atmosphere/turb-type", _TURB_MILSPEC if severity else 0)
            write("atmosphere/turbulence/milspec/severity", severity)
            write("atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps",
                  _TURB_WIND20_KT[severity] * KT / FT)
        return value

    def _apply_mass(self) -> None:
        """Write the SIM_MASS_ADD point mass and the SIM_CG_X ballast pair (faults.py)."""
        index = self.model.point_mass_index
        added_kg, shift_m = self.values["SIM_MASS_ADD"], self.values["SIM_CG_X"]
        self._write(f"inertia/pointmass-weight-lbs[{index['fault-mass-add']}]", added_kg / LB)
        # The pair +M at CG + dx, -M at CG: the CG moves by dx, the inertia about it is kept.
        ballast_kg = (self.mass_ref_kg + added_kg) if shift_m else 0.0
        moved = index["fault-cg-ballast-moved"]
        removed = index["fault-cg-ballast-removed"]
        # Structural frame: x positive aft, so a forward shift moves the ballast to smaller x.
        self._write(f"inertia/pointmass-location-X-inches[{moved}]",
                    self.cg_ref_in[0] - shift_m / INCH)
        self._write(f"inertia/pointmass-weight-lbs[{moved}]", ballast_kg / LB)
        self._write(f"inertia/pointmass-weight-lbs[{removed}]", -ballast_kg / LB)
