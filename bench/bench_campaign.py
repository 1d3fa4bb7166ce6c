"""Campaign speed-up: a 20-case campaign of short flights (8 s of sim, lockstep, 2 laws x 10
actuator delays), wall time with 1 worker and with 2 workers, and the speed-up (issue target:
2 workers at least 1.7x faster than 1; printed, never asserted), for each transport: the
in-memory pipe (one process a case, the campaign's default) and UDP (two processes a case).
Each count is flown twice, in the order 1, 2, 2, 1 workers (``ORDER``), each run from an empty
folder so that every case is flown; the figures are the means.

    .venv/bin/python bench/bench_campaign.py [CASES] [pipe|udp ...]
    .venv/bin/pytest bench/bench_campaign.py --benchmark-enable -s
"""

from __future__ import annotations

import sys
import tempfile
import textwrap
import time
from pathlib import Path


def write_spec(folder: Path, cases: int, transport: str) -> Path:
    delays = [round(0.005 * i, 3) for i in range(max(1, cases // 2))]
    spec = folder / "spec.toml"
    spec.write_text(textwrap.dedent(f"""
        name = "bench"
        scenario = "short.toml"  # mission/scenarios/short.toml
        seed = 1
        transport = "{transport}"
        metrics = ["bank_rms_after_deg", "disengagements"]
        [sweep]
        law = ["nominal", "ir_mrac"]
        act_delay_s = {delays!r}
        """))
    return spec


ORDER = (1, 2, 2, 1)
"""Worker counts in the order flown (A B B A): a machine whose load drifts during the
benchmark weighs on both counts alike."""


def measure(cases: int = 20, transport: str = "pipe") -> dict[str, float]:
    from mission.campaign import run_campaign

    out: dict[str, float] = {"wall_s_1": 0.0, "wall_s_2": 0.0, "failed_1": 0, "failed_2": 0}
    walls: dict[int, list[float]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as tmp:
        spec = write_spec(Path(tmp), cases, transport)
        for run, workers in enumerate(ORDER):
            t0 = time.perf_counter()
            result = run_campaign(spec, Path(tmp) / f"run{run}", workers, echo=False,
                                  plots=False)
            out[f"wall_s_{workers}"] += (time.perf_counter() - t0) / ORDER.count(workers)
            out["cases"] = len(result.rows)
            out[f"failed_{workers}"] += sum(r["status"] != "ok" for r in result.rows)
            walls[workers] += [float(r["wall_s"]) for r in result.rows]
    for workers, w in walls.items():
        out[f"case_max_s_{workers}"] = max(w)
        out[f"case_mean_s_{workers}"] = sum(w) / len(w)
    out["speedup"] = out["wall_s_1"] / out["wall_s_2"]
    return out


def report(r: dict[str, float], transport: str) -> str:
    return (f"{transport}: campaign of {r['cases']:.0f} cases (8 s flights), mean of two runs "
            f"each (order 1, 2, 2, 1 workers): 1 worker {r['wall_s_1']:.1f} s, "
            f"2 workers {r['wall_s_2']:.1f} s, speed-up x{r['speedup']:.2f} (target >= 1.7); "
            f"failed cases {r['failed_1']:.0f} / {r['failed_2']:.0f}; one case's wall time "
            f"mean {r['case_mean_s_1']:.1f} / {r['case_mean_s_2']:.1f} s, max "
            f"{r['case_max_s_1']:.1f} / {r['case_max_s_2']:.1f} s (1 / 2 workers)")


def test_bench_campaign(benchmark):  # noqa: ANN001 - pytest-benchmark fixture
    result = benchmark.pedantic(measure, rounds=1, iterations=1)
    print("\n" + report(result, "pipe"))
    benchmark.extra_info.update(result)


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    runs = {t: measure(n, t) for t in (sys.argv[2:] or ["pipe", "udp"])}
    for t, r in runs.items():
        print(report(r, t))
    if len(runs) == 2:
        pipe, udp = runs["pipe"], runs["udp"]
        print(f"pipe against udp, 1 worker: x{udp['wall_s_1'] / pipe['wall_s_1']:.2f}; "
              f"2 workers: x{udp['wall_s_2'] / pipe['wall_s_2']:.2f}")
