"""Speed of the JSBSim plant alone: c172p at 120 Hz, one simulated second per round.

Run: ``.venv/bin/pytest bench/bench_jsbsim.py --benchmark-enable -s``. Prints steps per second
and the real-time factor (simulated seconds per wall second), the figures the lockstep MAVLink
loop is compared with. Three cases: ``JsbsimAircraft.step`` (delay buffer, rate limit, mapping,
``FGFDMExec.run``), bare ``FGFDMExec.run`` (the plant's own overhead is the difference), and a
step with ``state()`` and ``truth()`` read every step (what a 120 Hz telemetry loop costs).
"""

from __future__ import annotations

import pytest

from plant_bridge.jsbsim_aircraft import JsbsimAircraft

STEPS = 120  # one simulated second at 120 Hz


def _report(benchmark, label: str) -> None:
    stats = benchmark.stats.stats
    figures = {}
    for which, seconds in (("mean", stats.mean), ("best", stats.min)):
        figures[f"steps_per_s_{which}"] = STEPS / seconds
        figures[f"real_time_factor_{which}"] = STEPS * (1 / 120) / seconds
    benchmark.extra_info.update(figures)
    f = figures
    print(f"\n{label}: {f['steps_per_s_mean']:,.0f} steps/s mean "
          f"(best {f['steps_per_s_best']:,.0f}), real-time factor "
          f"{f['real_time_factor_mean']:,.0f}x (best {f['real_time_factor_best']:,.0f}x)")


@pytest.fixture
def plant() -> JsbsimAircraft:
    aircraft = JsbsimAircraft("c172p", airspeed_mps=50.0, altitude_m=1000.0, dt_s=1 / 120)
    aircraft.set_controls(aircraft.trim)
    return aircraft


def test_plant_step(benchmark, plant):
    benchmark(plant.step, STEPS)
    _report(benchmark, "JsbsimAircraft.step, c172p 120 Hz")


def test_bare_fdm_run(benchmark, plant):
    fdm = plant._fdm  # the JSBSim executive underneath, for the overhead comparison

    def run() -> None:
        for _ in range(STEPS):
            fdm.run()

    benchmark(run)
    _report(benchmark, "FGFDMExec.run alone, c172p 120 Hz")


def test_step_with_state_and_truth(benchmark, plant):
    def run() -> None:
        for _ in range(STEPS):
            plant.step()
            plant.state()
            plant.truth()

    benchmark(run)
    _report(benchmark, "step + state() + truth() each step, c172p 120 Hz")
