"""Campaign speed-up (``mission.bench.campaign``): a 20-case campaign of 8 s flights, wall time
with 1 worker and with 2 workers, per worker real-time factor and scaling, for each transport
(the in-memory pipe, the campaign's default, and UDP); printed, never asserted.

    .venv/bin/python bench/bench_campaign.py [CASES] [pipe|udp ...]
    .venv/bin/pytest bench/bench_campaign.py --benchmark-enable -s
"""

from __future__ import annotations

import sys

from mission.bench.campaign import measure_campaign, report_campaign


def test_bench_campaign(benchmark):  # noqa: ANN001 - pytest-benchmark fixture
    result = benchmark.pedantic(measure_campaign, rounds=1, iterations=1)
    print("\n" + report_campaign(result, "pipe"))
    benchmark.extra_info.update(result)


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    runs = {t: measure_campaign(n, t) for t in (sys.argv[2:] or ["pipe", "udp"])}
    for t, r in runs.items():
        print(report_campaign(r, t))
    if len(runs) == 2:
        pipe, udp = runs["pipe"], runs["udp"]
        print(f"pipe against udp, 1 worker: x{udp['wall_s_1'] / pipe['wall_s_1']:.2f}; "
              f"2 workers: x{udp['wall_s_2'] / pipe['wall_s_2']:.2f}")
