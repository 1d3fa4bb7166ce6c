"""``mission bench``: the speed figures of the closed loop, from one run of the benchmark
flights (``mission/scenarios/bench.toml``, c172p, 50 Hz frames, 120 Hz JSBSim, the internals
recorded every frame).

The package by responsibility: ``plant`` (JSBSim alone), ``flight`` (one ``mission fly`` and
its figures), ``control`` (the control step timed), ``campaign`` (a campaign on 1 and 2
workers), ``run`` (all of them: ``run_bench``), ``cli``; ``frame_stages`` (where a real-time
frame's latency goes, stage by stage: ``python -m mission.bench.frame_stages``). The scripts
in ``bench/`` print the same measurements under pytest-benchmark.
"""

from .cli import add_bench_parser
from .run import KEYS, run_bench

__all__ = ["KEYS", "add_bench_parser", "run_bench"]
