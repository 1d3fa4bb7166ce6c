"""Record what ``FlightController.step`` is given in a real lockstep flight: every frame's
measurement and commands, as ``short_flight.npz`` beside this file (``FIELDS`` columns).

    .venv/bin/python tests/control/data/record_flight.py [SCENARIO] [LAW]

(default: mission/scenarios/short.toml flown by ir_mrac over the in-memory pipe: the same
MAVLink bytes as two processes over UDP, lockstep). Only the engaged frames' calls are
recorded, the throwaway warm-up step of ``companion.loop.new_controller`` excluded.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from companion import core
from mission.fly.run import fly

FIELDS = ("roll", "pitch", "p", "q", "r", "airspeed", "altitude", "climb", "alpha", "beta",
          "aileron", "elevator", "rudder", "throttle", "bank_rad", "sideslip_rad",
          "airspeed_mps", "altitude_m")
OUT = Path(__file__).with_name("short_flight.npz")


def record(scenario: str, law: str) -> np.ndarray:
    rows: dict[int, list[list[float]]] = {}
    step = core.FlightController.step

    def recording(self, m, c):
        a = m.applied
        rows.setdefault(id(self), []).append([
            m.roll, m.pitch, m.p, m.q, m.r, m.airspeed, m.altitude, m.climb, m.alpha, m.beta,
            a["aileron"], a["elevator"], a["rudder"], a["throttle"], c.bank_rad,
            c.sideslip_rad, c.airspeed_mps, c.altitude_m])
        return step(self, m, c)

    core.FlightController.step = recording
    try:
        with tempfile.TemporaryDirectory() as out:
            fly(scenario, law=law, out_dir=out, transport="pipe")
    finally:
        core.FlightController.step = step
    flown = max(rows.values(), key=len)  # the engaged controller, not the warm-up twin
    return np.array(flown)


if __name__ == "__main__":
    scenario = sys.argv[1] if len(sys.argv) > 1 else "mission/scenarios/short.toml"
    law = sys.argv[2] if len(sys.argv) > 2 else "ir_mrac"
    frames = record(scenario, law)
    np.savez_compressed(OUT, frames=frames, fields=np.array(FIELDS), scenario=scenario,
                        law=law)
    print(f"{OUT}: {frames.shape[0]} frames")
