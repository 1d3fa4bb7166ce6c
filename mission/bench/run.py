"""``run_bench``: the benchmark flights of ``mission bench``, one run, and the figures."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TextIO

from ..scenario import DEFAULT_SCENARIO
from .campaign import measure_campaign, report_campaign
from .control import control_step_us
from .flight import arrival_text, measure_flight, report_flight
from .plant import jsbsim_alone_x

BENCH_SCENARIO = DEFAULT_SCENARIO.parent / "bench.toml"
KEYS = ("jsbsim_alone_x", "lockstep_pipe_x", "lockstep_udp_x", "control_step_us_median",
        "control_step_us_p99", "latency_ms_p50", "latency_ms_p99", "campaign_x_per_worker",
        "campaign_scaling")
"""The figures, in the order printed (``--json``: exactly these keys)."""


def run_bench(scenario: str | Path = BENCH_SCENARIO, campaign_cases: int = 20,
              control_steps: int = 5000, law: str = "ir_mrac",
              log: TextIO | None = None, realtime_options: tuple[str, ...] = ()
              ) -> tuple[dict[str, float], str]:
    """Fly the benchmark flights of ``scenario`` with ``law`` (lockstep over the pipe and over
    UDP, then real time over UDP, its companion with ``realtime_options``), time the control
    step and a campaign of ``campaign_cases`` 8 s flights on 1 and 2 workers; each part's
    line goes to ``log``. The figures (``KEYS``), and the line of the real-time latency from
    the datagrams' arrival (``flight.arrival_text``)."""
    from ..scenario import load_scenario

    log = log or sys.stderr
    scn = load_scenario(scenario)

    def say(text: str) -> None:
        print(f"mission bench: {text}", file=log, flush=True)

    pipe = measure_flight(scn.path, law, "pipe")
    say(report_flight(pipe))
    udp = measure_flight(scn.path, law, "udp")
    say(report_flight(udp))
    alone = jsbsim_alone_x(pipe["sim_s"], scn.aircraft, scn.airspeed_mps, scn.altitude_m,
                           scn.heading_deg)
    say(f"JSBSim alone ({scn.aircraft}, 120 Hz, {pipe['sim_s']:.0f} s sim): x{alone:.0f}")
    step = control_step_us(law, control_steps)
    say(f"control step ({law}, c172p, {control_steps} steps): median {step['median']:.1f} us, "
        f"p99 {step['p99']:.1f} us")
    live = measure_flight(scn.path, law, "udp", realtime=True,
                          companion_options=realtime_options)
    say(report_flight(live))
    camp = measure_campaign(campaign_cases, "pipe")
    say(report_campaign(camp, "pipe"))
    return {"jsbsim_alone_x": round(alone, 1),
            "lockstep_pipe_x": round(pipe["bridge_rtf"], 2),
            "lockstep_udp_x": round(udp["bridge_rtf"], 2),
            "control_step_us_median": round(step["median"], 2),
            "control_step_us_p99": round(step["p99"], 2),
            "latency_ms_p50": round(live["loop_us_median"] / 1000.0, 3),
            "latency_ms_p99": round(live["loop_us_p99"] / 1000.0, 3),
            "campaign_x_per_worker": round(camp["x_per_worker"], 2),
            "campaign_scaling": round(camp["scaling"], 3)}, arrival_text(live)
