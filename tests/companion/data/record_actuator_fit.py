"""Record what ``ActuatorDelayEstimator`` is fed in a real lockstep flight: every sample and
every ``update``, in the loop's order, as ``actuator_fit_flight.npz`` beside this file.

    .venv/bin/python tests/companion/data/record_actuator_fit.py [SCENARIO] [LAW]

(default: mission/scenarios/bench.toml flown by ir_mrac over the in-memory pipe: bank steps of
+-30 deg, the aileron effectiveness down to 60 % at 15 s). ``calls`` rows are
[kind, t_s, a, b, c] with kind ``KINDS``' index (update: no arguments).
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from companion.actuator_delay import ActuatorDelayEstimator
from mission.fly.run import fly

KINDS = ("add_state", "add_sideslip", "add_input", "update")
OUT = Path(__file__).with_name("actuator_fit_flight.npz")


def record(scenario: str, law: str) -> np.ndarray:
    calls: dict[int, list[list[float]]] = {}
    originals = {kind: getattr(ActuatorDelayEstimator, kind) for kind in KINDS}

    def recording(kind: str):
        original = originals[kind]

        def method(self, *args):
            row = [float(KINDS.index(kind)), *map(float, args)]
            calls.setdefault(id(self), []).append(row + [0.0] * (5 - len(row)))
            return original(self, *args)
        return method

    for kind in KINDS:
        setattr(ActuatorDelayEstimator, kind, recording(kind))
    try:
        with tempfile.TemporaryDirectory() as out:
            fly(scenario, law=law, out_dir=out, transport="pipe")
    finally:
        for kind, original in originals.items():
            setattr(ActuatorDelayEstimator, kind, original)
    return np.array(max(calls.values(), key=len))


if __name__ == "__main__":
    scenario = sys.argv[1] if len(sys.argv) > 1 else "mission/scenarios/bench.toml"
    law = sys.argv[2] if len(sys.argv) > 2 else "ir_mrac"
    calls = record(scenario, law)
    np.savez_compressed(OUT, calls=calls, scenario=scenario, law=law)
    print(f"{OUT}: {len(calls)} calls, {int(np.sum(calls[:, 0] == 3))} updates")
