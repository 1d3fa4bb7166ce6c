"""Calibrated and true airspeed in the International Standard Atmosphere.

The autopilot reports calibrated airspeed (ArduPilot's VFR_HUD.airspeed, what a pitot reads;
the fake vehicle sends JSBSim's ``vc``), and ground commands are calibrated too
(MAV_CMD_DO_CHANGE_SPEED, a scenario's ``airspeed_mps``). The chapter 6 energies
(H = h + V^2 / 2g, Eq 6.14) and the linear models they are designed on (u, w) are in true
airspeed, so the companion converts at its edge, as ArduPilot's TECS does with its EAS2TAS.

Subsonic pitot relations with the ISA at the pressure altitude (taken as the altitude the
autopilot reports: the companion has no static pressure or temperature of its own; off-ISA
days shift the ratio by a few percent): impact pressure from calibrated airspeed at sea
level, Mach from impact and static pressure, true airspeed from Mach and the local speed of
sound. Valid below 20 km and Mach 1.
"""

from __future__ import annotations

import math

G0 = 9.80665
R_AIR = 287.053
GAMMA = 1.4
T0, P0 = 288.15, 101325.0
LAPSE = 0.0065
TROPOPAUSE_M = 11000.0
CEILING_M = 20000.0
A0 = math.sqrt(GAMMA * R_AIR * T0)


def isa(altitude_m: float) -> tuple[float, float]:
    """(temperature K, pressure Pa) of the ISA at ``altitude_m``, -500 m to 20 km."""
    if not (math.isfinite(altitude_m) and -500.0 <= altitude_m <= CEILING_M):
        raise ValueError(f"altitude {altitude_m} m is outside the ISA model (-500..20000 m)")
    h = min(altitude_m, TROPOPAUSE_M)
    temperature = T0 - LAPSE * h
    pressure = P0 * (temperature / T0) ** (G0 / (R_AIR * LAPSE))
    if altitude_m > TROPOPAUSE_M:
        pressure *= math.exp(-G0 * (altitude_m - TROPOPAUSE_M) / (R_AIR * temperature))
    return temperature, pressure


def _check_speed(name: str, v: float) -> None:
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(f"{name} must be finite and >= 0, got {v}")


def true_from_calibrated(calibrated_mps: float, altitude_m: float) -> float:
    """True airspeed for ``calibrated_mps`` at ``altitude_m``."""
    _check_speed("calibrated airspeed", calibrated_mps)
    temperature, pressure = isa(altitude_m)
    impact = P0 * ((1.0 + 0.2 * (calibrated_mps / A0) ** 2) ** 3.5 - 1.0)
    mach = math.sqrt(5.0 * ((impact / pressure + 1.0) ** (2.0 / 7.0) - 1.0))
    if mach >= 1.0:
        raise ValueError(f"calibrated airspeed {calibrated_mps} m/s at {altitude_m} m is "
                         f"Mach {mach:.2f}: outside the subsonic pitot relation")
    return mach * math.sqrt(GAMMA * R_AIR * temperature)


def calibrated_from_true(true_mps: float, altitude_m: float) -> float:
    """Calibrated airspeed for ``true_mps`` at ``altitude_m`` (inverse of the above)."""
    _check_speed("true airspeed", true_mps)
    temperature, pressure = isa(altitude_m)
    mach = true_mps / math.sqrt(GAMMA * R_AIR * temperature)
    if mach >= 1.0:
        raise ValueError(f"true airspeed {true_mps} m/s at {altitude_m} m is Mach {mach:.2f}: "
                         "outside the subsonic pitot relation")
    impact = pressure * ((1.0 + 0.2 * mach * mach) ** 3.5 - 1.0)
    return A0 * math.sqrt(5.0 * ((impact / P0 + 1.0) ** (2.0 / 7.0) - 1.0))
