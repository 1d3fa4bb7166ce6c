"""The fake vehicle's own Python per frame: the bridge loop without a companion, minus JSBSim.

The vehicle (c172p, 50 Hz frames, 120 Hz integration) publishes what a companion asks for
(ATTITUDE, VFR_HUD, AOA_SSA, GLOBAL_POSITION_INT, SERVO_OUTPUT_RAW at 50 Hz, RC_CHANNELS at 10 Hz,
the rest at ArduPlane's 1 Hz) over UDP to a socket on 127.0.0.1 and writes its truth log; a clock
that never waits drives the frames. Times are this process's CPU time (``time.process_time``:
other processes on the machine change them less than wall time). ``frame_us`` is one frame;
``jsbsim_us`` is ``FGFDMExec.run`` alone times the integration steps of a frame (2.4 at 50/120
Hz), measured on the same model alone; ``python_us`` the difference. A second, instrumented
pass splits the frame by stage (each wrapped call costs ~0.3 us of its own) and times
``FGFDMExec.run`` inside the flight (``jsbsim_in_flight``: 2-3 times the figure alone here, the
model's caches cold from the Python around it). Figures are medians over repeats.

    .venv/bin/python bench/bench_vehicle.py [SIM_SECONDS] [REPEATS]
"""

from __future__ import annotations

import os
import socket
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

os.environ["MAVLINK20"] = "1"

COMPANION_STREAMS = ("ATTITUDE", "VFR_HUD", "AOA_SSA", "GLOBAL_POSITION_INT", "SERVO_OUTPUT_RAW")
STAGES = ("poll", "controls", "step", "state", "truth_log", "publish", "jsbsim_in_flight")


class NoWaitClock:
    """Every frame starts at once (the link is polled once, without waiting)."""

    def __init__(self, rate_hz: float) -> None:
        self.rate_hz = rate_hz

    def start(self) -> None:
        pass

    def wait_frame(self, poll: Callable[[float], None], answered: Callable[[], bool]) -> None:
        poll(0.0)


class _TimedRun:
    """An ``FGFDMExec`` whose ``run`` adds its CPU time to ``spent[stage]``."""

    def __init__(self, fdm: object, spent: dict[str, float], stage: str) -> None:
        self._fdm, self._spent, self._stage = fdm, spent, stage

    def run(self) -> bool:
        t = time.process_time()
        try:
            return self._fdm.run()
        finally:
            self._spent[self._stage] += time.process_time() - t

    def __getattr__(self, name: str) -> object:
        return getattr(self._fdm, name)


def _bridge(truth_path: Path, sink_port: int):  # noqa: ANN202
    from plant_bridge.autopilot_face import AutopilotFace
    from plant_bridge.bridge import Bridge, TruthLog
    from plant_bridge.jsbsim_aircraft import JsbsimAircraft
    from plant_bridge.mavlink_wire import mavlink

    plant = JsbsimAircraft("c172p", dt_s=1 / 120)
    face = AutopilotFace(plant, [f"udpout:127.0.0.1:{sink_port}"])
    link = face.links[0]
    for name in COMPANION_STREAMS:
        face.streams.set_interval(link, getattr(mavlink, f"MAVLINK_MSG_ID_{name}"), 20_000)
    face.streams.set_interval(link, mavlink.MAVLINK_MSG_ID_RC_CHANNELS, 100_000)
    return Bridge(plant, face, NoWaitClock(50.0), truth_log=TruthLog(truth_path)), plant, face


def jsbsim_run_us(steps: int = 3000) -> float:
    """FGFDMExec.run alone on the trimmed c172p, us per integration step."""
    from plant_bridge.jsbsim_aircraft import JsbsimAircraft

    fdm = JsbsimAircraft("c172p", dt_s=1 / 120)._fdm
    t0 = time.process_time()
    for _ in range(steps):
        fdm.run()
    return (time.process_time() - t0) / steps * 1e6


def frame_us(sim_seconds: float, sink_port: int) -> float:
    """CPU time per frame of the whole vehicle, uninstrumented."""
    with tempfile.TemporaryDirectory() as d:
        bridge, _, face = _bridge(Path(d) / "truth.csv", sink_port)
        frames = int(sim_seconds * 50)
        t0 = time.process_time()
        bridge.run(max_frames=frames)
        wall = time.process_time() - t0
        face.close()
    return wall / frames * 1e6


def stage_us(sim_seconds: float, sink_port: int) -> dict[str, float]:
    """Per-frame CPU time of each stage (instrumented pass)."""
    with tempfile.TemporaryDirectory() as d:
        bridge, plant, face = _bridge(Path(d) / "truth.csv", sink_port)
        spent = dict.fromkeys(STAGES, 0.0)

        def timed(stage: str, fn: Callable) -> Callable:
            def call(*a, **k):  # noqa: ANN002, ANN003, ANN202
                t = time.process_time()
                try:
                    return fn(*a, **k)
                finally:
                    spent[stage] += time.process_time() - t
            return call

        face.poll = timed("poll", face.poll)
        face.controls = timed("controls", face.controls)
        face.publish = timed("publish", face.publish)
        plant.step = timed("step", plant.step)
        plant.state = timed("state", plant.state)
        bridge.truth_log.write = timed("truth_log", bridge.truth_log.write)
        plant._fdm = _TimedRun(plant._fdm, spent, "jsbsim_in_flight")
        frames = int(sim_seconds * 50)
        bridge.run(max_frames=frames)
        face.close()
    return {k: v / frames * 1e6 for k, v in spent.items()}


def main(argv: list[str]) -> None:
    sim_s = float(argv[0]) if argv else 30.0
    repeats = int(argv[1]) if len(argv) > 1 else 3
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    port = sink.getsockname()[1]
    try:
        per_step = statistics.median(jsbsim_run_us() for _ in range(repeats))
        total = statistics.median(frame_us(sim_s, port) for _ in range(repeats))
        stages = [stage_us(sim_s, port) for _ in range(repeats)]
    finally:
        sink.close()
    jsbsim = per_step * 120 / 50
    print(f"bench_vehicle: c172p, 50 Hz frames, 120 Hz integration, {sim_s:g} s sim, "
          f"median of {repeats}")
    print(f"frame_us {total:.1f}  jsbsim_us {jsbsim:.1f} ({per_step:.1f} per step x 2.4)  "
          f"python_us {total - jsbsim:.1f}")
    print("stages_us " + "  ".join(
        f"{k} {statistics.median(s[k] for s in stages):.1f}" for k in STAGES)
        + "  (step includes JSBSim)")
    in_flight = statistics.median(s["jsbsim_in_flight"] for s in stages)
    print(f"python_us without JSBSim in flight {total - in_flight:.1f}")


if __name__ == "__main__":
    main(sys.argv[1:])
