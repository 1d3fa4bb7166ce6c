"""Microseconds per controller step: the chapter 6 adaptive controller and the fixed TECS.

Run: .venv/bin/pytest bench/bench_energy.py --benchmark-enable
"""

import pytest

from companion.control.energy import LongitudinalInputs
from mission.examples import tecs


def _inputs(k: int) -> LongitudinalInputs:
    return LongitudinalInputs(airspeed_mps=28.0 + 1e-3 * (k % 7), altitude_m=4572.0,
                              climb_mps=0.01, pitch_rad=0.149, pitch_rate_rps=0.001,
                              alpha_rad=0.149, throttle_applied=0.0, elevator_applied=0.0,
                              airspeed_cmd_mps=30.0, altitude_cmd_m=4582.0)


@pytest.mark.parametrize("case", ["nominal_clean", "inner_only", "inner_outer", "fixed_tecs"])
def test_controller_step(benchmark, case):
    ctrl = tecs.make_controller(case, tecs.airframe_model())
    inputs = [_inputs(k) for k in range(100)]
    state = {"k": 0}

    def step():
        state["k"] += 1
        return ctrl.step(inputs[state["k"] % 100])

    benchmark(step)
    mean_us = benchmark.stats.stats.mean * 1e6
    print(f"\n{case}: {mean_us:.1f} us per controller step")
