"""Lockstep real-time factor of the fake vehicle, beside JSBSim stepping alone.

The bridge (c172p, 50 Hz frames, 120 Hz integration, lockstep) runs in this process; a minimal
pymavlink companion in a *separate process* answers every frame's ATTITUDE with an
RC_CHANNELS_OVERRIDE over UDP on 127.0.0.1. Then the same JSBSim aircraft steps alone for the
same sim time. The figure is the ratio of the two real-time factors (the cost of the MAVLink face,
the stabilizer, the UDP round trip and the companion).

    .venv/bin/python bench/bench_lockstep.py [SIM_SECONDS]
    .venv/bin/pytest bench/bench_lockstep.py --benchmark-enable
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys

os.environ["MAVLINK20"] = "1"

NOOP = [65535] * 8


def companion(port: int) -> None:
    """Answer every ATTITUDE until the bridge goes quiet for 2 s."""
    from pymavlink import mavutil

    m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                   source_component=190, dialect="ardupilotmega")
    print("ready", flush=True)
    if m.recv_match(type="HEARTBEAT", blocking=True, timeout=30) is None:
        return
    m.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                            mavutil.mavlink.MAVLINK_MSG_ID_ATTITUDE, 20000, 0, 0, 0, 0, 0)
    m.mav.rc_channels_override_send(1, 1, *NOOP)
    while True:
        msg = m.recv_match(type="ATTITUDE", blocking=True, timeout=2.0)
        if msg is None:
            return
        m.mav.rc_channels_override_send(1, 1, *NOOP)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def measure(sim_seconds: float = 30.0) -> dict[str, float]:
    """Real-time factors: lockstep with a companion process, and JSBSim alone."""
    from mission.bench.plant import jsbsim_alone_x
    from plant_bridge.autopilot_face import AutopilotFace
    from plant_bridge.bridge import Bridge
    from plant_bridge.clock import LockstepClock
    from plant_bridge.jsbsim_aircraft import JsbsimAircraft

    port = _free_port()
    proc = subprocess.Popen([sys.executable, __file__, "--companion", str(port)],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        plant = JsbsimAircraft("c172p", airspeed_mps=50.0, altitude_m=1000.0, dt_s=1 / 120)
        face = AutopilotFace(plant, [f"udpout:127.0.0.1:{port}"], start_armed=True)
        clock = LockstepClock(50.0, timeout_s=1.0)
        try:
            summary = Bridge(plant, face, clock, duration_s=sim_seconds).run()
        finally:
            face.close()
    finally:
        proc.wait(timeout=10)

    rtf_alone = jsbsim_alone_x(sim_seconds)
    return {
        "sim_s": summary.sim_time_s,
        "lockstep_rtf": summary.real_time_factor,
        "jsbsim_alone_rtf": rtf_alone,
        "ratio": summary.real_time_factor / rtf_alone,
        "lockstep_timeouts": summary.lockstep_timeouts,
        "answers": summary.counters["overrides_accepted"],
        "frames": summary.frames,
    }


def report(r: dict[str, float]) -> str:
    return (f"lockstep (c172p, 50 Hz frames, 120 Hz JSBSim, companion process answering every "
            f"frame over UDP): x{r['lockstep_rtf']:.1f} real time over {r['sim_s']:.0f} s sim "
            f"({r['answers']} answers / {r['frames']} frames, {r['lockstep_timeouts']} timeouts); "
            f"JSBSim alone: x{r['jsbsim_alone_rtf']:.0f}; ratio {r['ratio']:.3f}")


def test_bench_lockstep(benchmark):  # noqa: ANN001 - pytest-benchmark fixture
    result = benchmark.pedantic(measure, args=(20.0,), rounds=1, iterations=1)
    print("\n" + report(result))
    benchmark.extra_info.update(result)


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--companion":
        companion(int(sys.argv[2]))
    else:
        print(report(measure(float(sys.argv[1]) if len(sys.argv) > 1 else 30.0)))
