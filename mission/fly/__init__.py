"""``mission fly``: a scenario flown by ``plant-bridge`` and ``companion`` as two processes over
UDP on 127.0.0.1, the topology of a real flight (the vehicle sends to the companion's port:
bridge ``--out udpout:127.0.0.1:P``, companion ``--connect udpin:127.0.0.1:P``), or with
``--transport pipe`` both in this process over an in-memory byte pipe carrying the same bytes
(``pipe_flight``: the same results in lockstep).

The same scenario file goes to both: the bridge reads its ``[[fault]]`` table (and gets the
aircraft, initial condition and duration on its command line), the companion its
``[[command]]`` schedule (and the controller file of ``[controller]``). The bridge starts armed
in MANUAL, in lockstep by default (``realtime=True``: real time), with a 2 s lockstep timeout
(so a loaded machine never times a frame out, which would make the flight depend on wall
time) and held at frame 0 until the companion's first override (``--wait-for-companion-s``):
two lockstep runs of one scenario fly the same frames and give the same ``results.json``.
Both processes stop at the scenario's duration of vehicle time.

Output folder (``runs/<scenario>/<law>/`` unless given): ``companion.tlog`` (every message in
and out), ``truth.csv`` (the plant's truth, one row per frame), ``bridge.log`` and
``companion.log`` (the processes' own output), ``results.json`` (only what the flight
determines: deterministic) and ``timing.json`` (wall time, real-time factor, loop latency:
not deterministic).

Metrics (``mission.metrics.flight_metrics``) are computed from the tlog alone (decoded by
pymavlink, ``tlog_messages``), as a review of a real flight would be: vehicle time is
ATTITUDE.time_boot_ms; at each vehicle frame the bank is ATTITUDE.roll, sideslip the AOA_SSA.SSA
and airspeed and altitude the VFR_HUD that follow that ATTITUDE (the same frame);
the reference bank is the companion's ``lat_phi_r`` and the engaged flag its ``engaged``, both
NAMED_VALUE_FLOAT aligned by their time_boot_ms (a frame without them counts as disengaged:
the companion publishes only while engaged). Disengagements are the companion's STATUSTEXT
"companion: DISENGAGED: <reason>" at the vehicle time of the last ATTITUDE before them; the
stop at the end of the scenario is not one.

A bad scenario, a missing controller file, a process that fails or dies: one line
(``FlyError`` / ``ConfigError``), the other process stopped, everything already written kept.

The package by responsibility: ``flight`` (what a flight is, both sides' arguments), ``udp``
(the two processes), ``pipe_flight`` (both sides in this process), ``tlog`` (reading the
companion's log), ``results`` (results.json, timing.json, the table), ``run`` (``fly``,
``compare``), ``cli`` (``mission fly``).
"""

from .cli import add_fly_parser
from .flight import FlyError
from .run import TRANSPORTS, compare, fly
from .tlog import read_tlog, tlog_messages
from .udp import Flight, free_udp_port

__all__ = ["TRANSPORTS", "Flight", "FlyError", "add_fly_parser", "compare", "fly",
           "free_udp_port", "read_tlog", "tlog_messages"]
