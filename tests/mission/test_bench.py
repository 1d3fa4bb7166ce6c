"""``mission bench``'s shape on tiny settings (a 3 s flight, a 2-case campaign, 50 control
steps): every figure present, a number, and ``--json``'s last line exactly the keys. No timing
is asserted: the figures are wall time on a shared machine."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

from mission.bench import KEYS
from mission.scenario import DEFAULT_SCENARIO

ISSUE_KEYS = ("jsbsim_alone_x", "lockstep_pipe_x", "lockstep_udp_x", "control_step_us_median",
              "control_step_us_p99", "latency_ms_p50", "latency_ms_p99",
              "campaign_x_per_worker", "campaign_scaling")
"""The keys issue 13 item 5 names."""


def tiny_scenario(folder: Path) -> Path:
    """``short.toml`` cut to 3 s (the fault at 2 s)."""
    text = (DEFAULT_SCENARIO.parent / "short.toml").read_text()
    for old, new in (("duration_s = 8.0", "duration_s = 3.0"), ("fault_t_s = 4.0",
                     "fault_t_s = 2.0"), ("[0.0, 8.0]", "[0.0, 3.0]"), ("t_s = 4.0", "t_s = 2.0"),
                     ('file = "c172p.toml"', f'file = "{DEFAULT_SCENARIO.parents[2]}/companion/'
                                             'designs/c172p.toml"')):
        assert old in text, old
        text = text.replace(old, new)
    path = folder / "tiny.toml"
    path.write_text(text)
    return path


def mission(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mission.cli", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


def test_bench_prints_every_figure_and_json_last(tmp_path: Path) -> None:
    assert KEYS == ISSUE_KEYS
    proc = mission("bench", "--json", "--scenario", str(tiny_scenario(tmp_path)),
                   "--campaign-cases", "2", "--control-steps", "50", "--cpu", "0", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    figures = json.loads(lines[-1])
    assert tuple(figures) == ISSUE_KEYS
    assert all(isinstance(v, int | float) and math.isfinite(v) and v > 0
               for v in figures.values()), figures
    table = dict(line.split() for line in lines[:-1])
    assert tuple(table) == ISSUE_KEYS
    assert all(float(table[k]) == figures[k] for k in ISSUE_KEYS)
    # each part said what it flew, on stderr (the campaign: 2 cases, none failed)
    assert proc.stderr.count("mission bench: ") == 6, proc.stderr
    assert "campaign of 2 cases" in proc.stderr and "failed cases 0 / 0" in proc.stderr
    assert " over pipe in lockstep" in proc.stderr
    assert " over udp in real time (companion --cpu 0)" in proc.stderr


def test_bench_without_json_and_a_bad_setting_is_one_line(tmp_path: Path) -> None:
    proc = mission("bench", "--campaign-cases", "1", cwd=tmp_path)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mission bench: error:"), err
    assert "--campaign-cases" in err[0]
