"""Airspeed in the International Standard Atmosphere, as the fake vehicle computes it (its own
copy: the companion has another, checked against this one by ``tests/contract``)."""

from __future__ import annotations

import math


def calibrated_from_true(true_mps: float, altitude_m: float) -> float:
    """Calibrated airspeed for ``true_mps`` at ``altitude_m`` in the ISA (subsonic pitot)."""
    temperature = 288.15 - 0.0065 * min(altitude_m, 11000.0)
    pressure = 101325.0 * (temperature / 288.15) ** 5.25588
    if altitude_m > 11000.0:
        pressure *= math.exp(-9.80665 * (altitude_m - 11000.0) / (287.053 * 216.65))
    gamma = 1.4
    a = math.sqrt(gamma * 287.053 * temperature)
    impact = pressure * ((1 + 0.2 * (true_mps / a) ** 2) ** 3.5 - 1)
    a0 = math.sqrt(gamma * 287.053 * 288.15)
    return a0 * math.sqrt(5 * ((impact / 101325.0 + 1) ** (2 / 7) - 1))
