"""The companion's control step on the shipped c172p design: ``FlightController.step``
(lateral + longitudinal) timed call by call on one measurement near trim, after a warm-up;
and the internals it publishes every frame (``FlightController.internals``). ``compiled``:
the compiled kernels (the default) or the numpy reference classes."""

from __future__ import annotations

import time
from collections.abc import Callable

WARMUP_STEPS = 200


def _controller(law: str, compiled: bool):
    """A controller of ``law`` on the shipped c172p design, a measurement near trim and
    commands."""
    from companion.cli import controller_path
    from companion.controller_config import load_controller
    from companion.core import Commands, FlightController, Measurement

    config = load_controller(controller_path("c172p")).with_law(law)
    fc = FlightController(config, compiled=compiled)
    t = config.trim
    m = Measurement(roll=0.1, pitch=0.05, p=0.01, q=0.0, r=0.0, airspeed=50.0, altitude=1000.0,
                    climb=0.0, alpha=0.05, beta=0.01,
                    applied={"aileron": t.aileron, "elevator": t.elevator, "rudder": t.rudder,
                             "throttle": t.throttle})
    return fc, m, Commands(bank_rad=0.2, airspeed_mps=50.0, altitude_m=1000.0)


def control_step(law: str, internals: bool = False,
                 compiled: bool = True) -> Callable[[], None]:
    """One frame's control step of ``law`` (and the internals for publishing, if asked)."""
    fc, m, c = _controller(law, compiled)

    def step() -> None:
        fc.step(m, c)
        if internals:
            fc.internals()
    return step


def control_step_us(law: str = "ir_mrac", steps: int = 5000,
                    compiled: bool = True) -> dict[str, float]:
    """Median and 99th percentile of ``steps`` timed control steps, microseconds."""
    return _timed(control_step(law, compiled=compiled), steps)


def internals_us(law: str = "ir_mrac", steps: int = 5000,
                 compiled: bool = True) -> dict[str, float]:
    """Median and 99th percentile of ``steps`` timed ``internals()`` calls (one after each
    control step), microseconds."""
    fc, m, c = _controller(law, compiled)
    return _timed(fc.internals, steps, between=lambda: fc.step(m, c))


def _timed(call: Callable[[], object], steps: int,
           between: Callable[[], object] | None = None) -> dict[str, float]:
    for _ in range(WARMUP_STEPS):
        call()
    times = []
    clock = time.perf_counter_ns
    for _ in range(steps):
        if between is not None:
            between()
        t0 = clock()
        call()
        times.append(clock() - t0)
    times.sort()
    return {"median": times[len(times) // 2] / 1e3,
            "p99": times[min(len(times) - 1, int(0.99 * len(times)))] / 1e3, "steps": steps}
