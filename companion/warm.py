"""Compile the control kernels into numba's on-disk cache before the first flight.

``python -m companion.warm`` builds the compiled controller of every lateral law on the shipped
c172p design (every shipped design runs the same kernels: their arrays differ in size only, not
in type) and an actuator delay estimator (``companion.actuator_fit_kernel``), which compiles
each kernel once and writes it beside its module's source (``__pycache__``); a later build
anywhere loads it in a fraction of a second. ``make install`` runs it, so that a companion's
first start, or a test's, never waits for the compiler.
"""

from __future__ import annotations

import time

from .actuator_delay import ActuatorDelayEstimator
from .cli import controller_path
from .controller_config import load_controller
from .core import FlightController
from .lateral import LAWS


def main() -> int:
    config = load_controller(controller_path("c172p"))
    t0 = time.perf_counter()
    for law in LAWS:
        FlightController(config.with_law(law), compiled=True)
    ActuatorDelayEstimator(config.lateral.A_p, config.lateral.B_p, config.rate_hz)
    print(f"companion: control kernels compiled and cached for {', '.join(LAWS)} and the "
          f"actuator delay fit in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
