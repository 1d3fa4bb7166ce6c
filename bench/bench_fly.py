"""Lockstep real-time factor of ``mission fly`` (``mission.bench.flight``: plant-bridge and
companion processes over UDP), beside the JSBSim plant stepping alone
(``mission.bench.plant``) for the same sim time; the ratio bridge / alone is the cost of the
MAVLink face, the stabilizer, the UDP round trip and the companion's control step.

    .venv/bin/python bench/bench_fly.py [SCENARIO.toml] [LAW]     # default: the 240 s flight
    .venv/bin/pytest bench/bench_fly.py --benchmark-enable -s      # the 240 s default flight
"""

from __future__ import annotations

import sys

from mission.bench.flight import measure_flight, report_flight
from mission.bench.plant import jsbsim_alone_x


def measure(scenario: str | None = None, law: str | None = None) -> dict[str, float]:
    from mission.scenario import load_scenario

    r = measure_flight(scenario, law)
    scn = load_scenario(scenario)
    r["jsbsim_alone_rtf"] = jsbsim_alone_x(r["sim_s"], scn.aircraft, scn.airspeed_mps,
                                           scn.altitude_m, scn.heading_deg)
    r["ratio"] = r["bridge_rtf"] / r["jsbsim_alone_rtf"]
    return r


def report(r: dict[str, float]) -> str:
    return (f"{report_flight(r)}; JSBSim alone x{r['jsbsim_alone_rtf']:.0f}; "
            f"ratio {r['ratio']:.3f}")


def test_bench_fly(benchmark):  # noqa: ANN001 - pytest-benchmark fixture
    result = benchmark.pedantic(measure, rounds=1, iterations=1)
    print("\n" + report(result))
    benchmark.extra_info.update(result)


if __name__ == "__main__":
    args = sys.argv[1:]
    print(report(measure(args[0] if args else None, args[1] if len(args) > 1 else None)))
