"""Campaign speed: a campaign of short flights (``mission/scenarios/short.toml``, 8 s of sim,
lockstep, 2 laws x ``cases / 2`` actuator delays), wall time with 1 worker and with 2 workers,
for a transport (the in-memory pipe, the campaign's default, or UDP). Each count is flown twice,
in the order 1, 2, 2, 1 workers (``ORDER``), each run from an empty folder so that every case is
flown; the figures are the means.

- ``x_per_worker``: simulated seconds flown per wall second by one worker (the 1-worker runs);
- ``speedup``: wall time with 1 worker / with 2;
- ``scaling``: ``speedup / 2``, the share of the second worker's capacity the campaign gets
  (1.0: two workers fly twice as fast as one);
- ``machine_scaling``: the same ratio for a fixed CPU-bound job (``cpu_job``) run alone and in
  two processes at once, before each campaign run: what the machine itself allows at that time
  (on 2 cores shared with other work, a second worker gets less than a free core). A pipe
  flight is one thread (``mission.fly.turns``), so one worker uses one core and the two
  figures compare like with like."""

from __future__ import annotations

import tempfile
import textwrap
import time
from pathlib import Path

ORDER = (1, 2, 2, 1)
"""Worker counts in the order flown (A B B A): a machine whose load drifts during the
benchmark weighs on both counts alike."""
CPU_JOB_LOOPS = 3_000_000
"""Iterations of ``cpu_job`` (0.41 s here at load 5)."""


def cpu_job(loops: int = CPU_JOB_LOOPS) -> float:
    """Wall seconds of a fixed pure-Python CPU-bound loop in this process."""
    t0 = time.perf_counter()
    x = 0
    for i in range(loops):
        x ^= i * i
    return time.perf_counter() - t0


def machine_scaling(loops: int = CPU_JOB_LOOPS) -> float:
    """``cpu_job`` alone / the mean of two at once in two processes: 1.0 when the second process
    gets a whole free core, 0.5 when the two share one."""
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(2) as pool:
        list(pool.map(cpu_job, [1000, 1000]))  # both processes up before the timing
        alone = pool.submit(cpu_job, loops).result()
        both = list(pool.map(cpu_job, [loops, loops]))
    return alone / (sum(both) / 2)


def write_spec(folder: Path, cases: int, transport: str) -> Path:
    delays = [round(0.005 * i, 3) for i in range(max(1, cases // 2))]
    spec = folder / "spec.toml"
    spec.write_text(textwrap.dedent(f"""
        name = "bench"
        scenario = "short.toml"  # mission/scenarios/short.toml
        seed = 1
        transport = "{transport}"
        metrics = ["bank_rms_after_deg", "disengagements", "vehicle_time_s"]
        [sweep]
        law = ["nominal", "ir_mrac"]
        act_delay_s = {delays!r}
        """))
    return spec


def measure_campaign(cases: int = 20, transport: str = "pipe") -> dict[str, float]:
    """The figures of the module docstring, and each case's wall time."""
    from ..campaign import run_campaign

    out: dict[str, float] = {"wall_s_1": 0.0, "wall_s_2": 0.0, "failed_1": 0, "failed_2": 0,
                             "machine_scaling": 0.0}
    walls: dict[int, list[float]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as tmp:
        spec = write_spec(Path(tmp), cases, transport)
        for run, workers in enumerate(ORDER):
            out["machine_scaling"] += machine_scaling() / len(ORDER)
            t0 = time.perf_counter()
            result = run_campaign(spec, Path(tmp) / f"run{run}", workers, echo=False,
                                  plots=False)
            out[f"wall_s_{workers}"] += (time.perf_counter() - t0) / ORDER.count(workers)
            out["cases"] = len(result.rows)
            out["sim_s"] = sum(float(r["vehicle_time_s"] or 0.0) for r in result.rows)
            out[f"failed_{workers}"] += sum(r["status"] != "ok" for r in result.rows)
            walls[workers] += [float(r["wall_s"]) for r in result.rows]
    for workers, w in walls.items():
        out[f"case_max_s_{workers}"] = max(w)
        out[f"case_mean_s_{workers}"] = sum(w) / len(w)
    out["speedup"] = out["wall_s_1"] / out["wall_s_2"]
    out["scaling"] = out["speedup"] / 2
    out["x_per_worker"] = out["sim_s"] / out["wall_s_1"]
    return out


def report_campaign(r: dict[str, float], transport: str) -> str:
    return (f"{transport}: campaign of {r['cases']:.0f} cases ({r['sim_s']:.0f} s of sim), "
            f"mean of two runs each (order 1, 2, 2, 1 workers): 1 worker {r['wall_s_1']:.1f} s "
            f"(x{r['x_per_worker']:.1f} real time per worker), 2 workers {r['wall_s_2']:.1f} s, "
            f"speed-up x{r['speedup']:.2f} (scaling {r['scaling']:.2f}; the machine's own, a "
            f"CPU-bound job in 1 and 2 processes: {r['machine_scaling']:.2f}); failed cases "
            f"{r['failed_1']:.0f} / {r['failed_2']:.0f}; one case's wall time mean "
            f"{r['case_mean_s_1']:.1f} / {r['case_mean_s_2']:.1f} s, max "
            f"{r['case_max_s_1']:.1f} / {r['case_max_s_2']:.1f} s (1 / 2 workers)")
