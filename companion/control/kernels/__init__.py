"""The per-frame control math compiled: one numba call per loop per frame.

Each kernel (``@njit(cache=True)``, no fastmath: IEEE arithmetic in the reference's order of
operations, so that the results agree with the numpy classes to rounding) steps one loop on
preallocated float64 buffers laid out by ``layout.Layout``: the lateral laws of the registry
(``lateral``), chapter 7's CG-MRAC (``ccf``), the chapter 6 energy controller (``energy``) and
the surface limiter (``limiter``). The numpy classes of ``companion.control`` stay the
readable reference: they carry the equation numbers and the decisions taken on the text; a
kernel cites them and follows them step for step
(tests/control/test_kernels_replay.py replays a recorded flight through both).

The wrappers (``CompiledLateral``, ``CompiledCCF``, ``CompiledEnergy``, ``CompiledLimiter``)
take their constants from a reference object built from the same design, compile (or load
from numba's on-disk cache) and warm their kernel on a scratch copy when built, never during
a flight, and give the internals as views on the state buffers (valid until the next step).
"""
