"""A closed loop as a user wires it on a real aircraft: ``plant-bridge`` -> MAVProxy (the router,
with its defaults) -> ``companion``, three real processes over loopback UDP in real time
(MAVProxy cannot do lockstep). Judged on the plant's truth log and the companion's tlog.

Also a script: ``python tests/companion/router_flight.py MAVPROXY SCENARIO OUT [--direct]``
flies SCENARIO once (``--direct``: without MAVProxy, for comparison) and writes
OUT/results.json.
"""

from __future__ import annotations

import csv
import json
import math
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

# as a script: the project before this folder (named like the package), tests/ for conftest
sys.path[:0] = [str(Path(__file__).resolve().parents[2]), str(Path(__file__).resolve().parents[1])]
from conftest import free_udp_port  # noqa: E402

from mission.fly.flight import bridge_args, companion_args  # noqa: E402
from mission.fly.results import flight_results  # noqa: E402
from mission.fly.tlog import FlightRecord, read_tlog  # noqa: E402
from mission.scenario import load_scenario  # noqa: E402

MAVPROXY_BIND_S = 2.0  # MAVProxy binds its ports while it loads its modules


@dataclass
class RouterFlight:
    truth: list[dict[str, float]]  # the plant's truth log
    record: FlightRecord  # the companion's tlog
    results: dict  # as results.json of ``mission fly``
    text: str  # the companion's stdout + stderr

    def max_bank_deg(self) -> float:
        return max(abs(math.degrees(r["roll_rad"])) for r in self.truth)


def _stop(p: subprocess.Popen) -> None:
    """SIGINT (the companion releases every channel and closes its tlog), then kill."""
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
    try:
        p.communicate(timeout=15.0)
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()


def fly_through_mavproxy(mavproxy: str | None, scenario: Path, out: Path) -> RouterFlight:
    """Fly ``scenario`` in real time through MAVProxy (None: the companion straight on the
    bridge's port); the logs go to ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    scn = load_scenario(scenario)
    router_port, companion_port = free_udp_port(), free_udp_port()
    truth, tlog = out / "truth.csv", out / "companion.tlog"
    procs: list[subprocess.Popen] = []
    # the output of MAVProxy and the companion goes to files: a pipe nobody reads could fill
    with (out / "mavproxy.txt").open("w") as mp_out, (out / "companion.txt").open("w") as c_out:
        try:
            if mavproxy is not None:
                procs.append(subprocess.Popen(
                    [mavproxy, "--master", f"udpin:127.0.0.1:{router_port}",
                     "--out", f"udpout:127.0.0.1:{companion_port}", "--daemon",
                     "--non-interactive", "--state-basedir", str(out),
                     "--logfile", str(out / "mavproxy.tlog")],
                    cwd=out, stdin=subprocess.DEVNULL, stdout=mp_out, stderr=subprocess.STDOUT))
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "companion.cli", "--connect",
                 f"udpin:127.0.0.1:{companion_port}", *companion_args(scn, scn.law, tlog)],
                stdout=c_out, stderr=subprocess.STDOUT))
            time.sleep(MAVPROXY_BIND_S)
            bridge = subprocess.Popen(
                [sys.executable, "-m", "plant_bridge.cli", "--out",
                 f"udpout:127.0.0.1:{router_port if mavproxy else companion_port}",
                 *bridge_args(scn, truth, realtime=True)],
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            procs.append(bridge)
            _, bridge_err = bridge.communicate(timeout=scn.duration_s + 60)
        finally:
            for p in reversed(procs):
                _stop(p)
    if bridge.returncode != 0:
        raise RuntimeError(f"plant-bridge exited {bridge.returncode}: {bridge_err}")
    with truth.open(newline="") as fh:
        rows = [{k: float(v) for k, v in r.items() if k in ("t_s", "roll_rad")}
                for r in csv.DictReader(fh)]
    rec = read_tlog(tlog)
    results = flight_results(scn, scn.law, rec)
    return RouterFlight(rows, rec, results, (out / "companion.txt").read_text())


def main(argv: list[str]) -> int:
    mavproxy, scenario, out = str(Path(argv[0]).resolve()), Path(argv[1]), Path(argv[2])
    f = fly_through_mavproxy(None if "--direct" in argv else mavproxy, scenario, out)
    res = {**f.results, "true_bank_max_deg": round(f.max_bank_deg(), 3)}
    (out / "results.json").write_text(json.dumps(res, indent=2) + "\n")
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
