"""The companion's own costs: the control step (lateral + longitudinal, per lateral law) on the
shipped c172p design, and the loop latency (telemetry receipt to override sent) over UDP in
real time against the fake vehicle.

    .venv/bin/pytest bench/bench_companion.py --benchmark-enable -s
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest

from companion.cli import controller_path
from mission.bench.control import SLOW_US, control_step, step_tail_us

LAWS = ("nominal", "mrac", "cmrac", "ir_mrac", "cg_mrac")


@pytest.mark.parametrize("law", LAWS)
def test_control_step(benchmark, law):
    """Lateral + longitudinal control step and the internals for publishing, per frame."""
    benchmark(control_step(law, internals=True))


@pytest.mark.parametrize("law", LAWS)
def test_control_step_tail(benchmark, law):
    """Prints where the step's slow calls come from (``mission.bench.control.step_tail_us``)."""
    t = benchmark.pedantic(step_tail_us, args=(law,), rounds=1, iterations=1)
    print(f"\n{law}: step median {t['step_median']:.1f} us, p99 {t['step_p99']:.1f} us, "
          f"{t['step_slow_pct']:.2f}% over {SLOW_US:.0f} us; a spin as long as the median "
          f"beside it: p99 {t['spin_p99']:.1f} us, {t['spin_slow_pct']:.2f}% over "
          f"{SLOW_US:.0f} us; cold caches: "
          f"{t['cold_median']:.0f} us")


def test_loop_latency_realtime(benchmark):
    """A 20 s real-time flight over loopback UDP; prints the companion's latency median/p99."""
    from mission.fly import fly

    scenario = Path(__file__).resolve().parents[1] / "mission" / "scenarios" / "default.toml"
    text = scenario.read_text().replace("duration_s = 240.0", "duration_s = 20.0")
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "short.toml"
        spec.write_text(text.replace('file = "c172p.toml"',
                                     f'file = "{controller_path("c172p")}"'))
        spec.write_text(spec.read_text().replace("fault_t_s = 90.0", "fault_t_s = 10.0")
                        .replace("airspeed_step = [45.0, 75.0]", "airspeed_step = [2.0, 8.0]")
                        .replace("altitude_step = [165.0, 195.0]", "altitude_step = [12.0, 18.0]"))
        out = Path(tmp) / "flight"
        benchmark.pedantic(fly, args=(spec, "ir_mrac", out), kwargs={"realtime": True,
                                                                    "echo": False},
                           rounds=1, iterations=1)
        timing = json.loads((out / "timing.json").read_text())
    print(f"\nreal-time loop latency over UDP: median {timing['loop_us_median']:.0f} us, "
          f"p99 {timing['loop_us_p99']:.0f} us")
