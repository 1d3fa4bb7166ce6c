"""Lockstep real-time factor of ``mission fly`` (plant-bridge and companion processes over UDP),
beside the JSBSim plant stepping alone (``JsbsimAircraft.step``) for the same sim time.

Three figures: the whole flight (processes started, frame-0 hold, flight, tlog analysis not
included), the bridge's own loop (its summary line: frames flown in lockstep with the companion
answering every frame), and JSBSim alone; the ratio bridge / alone is the cost of the MAVLink
face, the stabilizer, the UDP round trip and the companion's control step.

    .venv/bin/python bench/bench_fly.py [SCENARIO.toml] [LAW]     # default: the 240 s flight
    .venv/bin/pytest bench/bench_fly.py --benchmark-enable -s      # the 240 s default flight
"""

from __future__ import annotations

import json
import re
import sys
import tempfile
import time
from pathlib import Path

SIM_RATE_HZ = 120.0  # plant-bridge's default integration rate


def measure(scenario: str | None = None, law: str | None = None) -> dict[str, float]:
    from mission.fly import fly
    from mission.scenario import load_scenario
    from plant_bridge.jsbsim_aircraft import JsbsimAircraft

    scn = load_scenario(scenario)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "flight"
        t0 = time.perf_counter()
        results = fly(scn.path, law, out, echo=False)
        wall_total = time.perf_counter() - t0
        timing = json.loads((out / "timing.json").read_text())
        bridge = (out / "bridge.log").read_text()
    m = re.search(r"(\d+) frames, ([\d.]+) s sim in ([\d.]+) s wall .*?held ([\d.]+) s", bridge)
    frames, sim_s, bridge_wall, held = (float(g) for g in m.groups())
    bridge_rtf = sim_s / max(1e-9, bridge_wall - held)

    alone = JsbsimAircraft(scn.aircraft, airspeed_mps=scn.airspeed_mps,
                           altitude_m=scn.altitude_m, heading_deg=scn.heading_deg,
                           dt_s=1.0 / SIM_RATE_HZ)
    alone.set_controls(alone.trim)
    steps = int(round(sim_s * SIM_RATE_HZ))
    t0 = time.perf_counter()
    for _ in range(steps // 12):
        alone.step(12)
    alone.step(steps % 12)
    alone_rtf = sim_s / (time.perf_counter() - t0)
    return {"scenario": scn.name, "law": results["law"], "sim_s": sim_s, "frames": frames,
            "flight_wall_s": timing["wall_s"], "fly_call_wall_s": wall_total,
            "flight_rtf": sim_s / timing["wall_s"], "bridge_rtf": bridge_rtf, "held_s": held,
            "jsbsim_alone_rtf": alone_rtf, "ratio": bridge_rtf / alone_rtf,
            "loop_us_median": timing["loop_us_median"], "loop_us_p99": timing["loop_us_p99"]}


def report(r: dict[str, float]) -> str:
    return (f"mission fly {r['scenario']}/{r['law']} in lockstep: {r['sim_s']:.0f} s sim in "
            f"{r['flight_wall_s']:.1f} s wall (x{r['flight_rtf']:.1f} real time, processes and "
            f"{r['held_s']:.1f} s start-up hold included; fly() call {r['fly_call_wall_s']:.1f} s "
            f"with the tlog analysis); bridge loop x{r['bridge_rtf']:.1f}; JSBSim alone "
            f"x{r['jsbsim_alone_rtf']:.0f}; ratio {r['ratio']:.3f}; companion loop median "
            f"{r['loop_us_median']:.0f} us, p99 {r['loop_us_p99']:.0f} us")


def test_bench_fly(benchmark):  # noqa: ANN001 - pytest-benchmark fixture
    result = benchmark.pedantic(measure, rounds=1, iterations=1)
    print("\n" + report(result))
    benchmark.extra_info.update(result)


if __name__ == "__main__":
    args = sys.argv[1:]
    print(report(measure(args[0] if args else None, args[1] if len(args) > 1 else None)))
