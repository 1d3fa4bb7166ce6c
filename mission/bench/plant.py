"""JSBSim alone: the airframe the flights fly, stepped for the same simulated time with nothing
around it (``JsbsimAircraft.step``, 12 integration steps a call),
the ceiling the closed loops are compared with."""

from __future__ import annotations

import time

SIM_RATE_HZ = 120.0
"""plant-bridge's default integration rate."""


def jsbsim_alone_x(sim_s: float, aircraft: str = "c172p", airspeed_mps: float = 50.0,
                   altitude_m: float = 1000.0, heading_deg: float = 0.0) -> float:
    """Simulated seconds per wall second of the trimmed airframe stepped for ``sim_s``."""
    from plant_bridge.jsbsim_aircraft import JsbsimAircraft

    plant = JsbsimAircraft(aircraft, airspeed_mps=airspeed_mps, altitude_m=altitude_m,
                           heading_deg=heading_deg, dt_s=1.0 / SIM_RATE_HZ)
    plant.set_controls(plant.trim)
    steps = int(round(sim_s * SIM_RATE_HZ))
    t0 = time.perf_counter()
    for _ in range(steps // 12):
        plant.step(12)
    plant.step(steps % 12)
    return sim_s / (time.perf_counter() - t0)
