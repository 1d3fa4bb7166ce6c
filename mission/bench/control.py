"""The companion's control step on the shipped c172p design: ``FlightController.step``
(lateral + longitudinal) timed call by call on one measurement near trim, after a warm-up;
and the internals it publishes every frame (``FlightController.internals``). ``compiled``:
the compiled kernels (the default) or the numpy reference classes. ``step_tail_us``: where
the step's slow calls come from."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

WARMUP_STEPS = 200
SLOW_US = 40.0
"""``step_tail_us``: a call slower than this counts as slow (the p99 target is 50 us)."""
COLD_BYTES = 32 << 20
"""``step_tail_us``: the buffer swept before each cold step (past this machine's caches)."""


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


def step_tail_us(law: str = "ir_mrac", steps: int = 5000, cold_steps: int = 300,
                 compiled: bool = True) -> dict[str, float]:
    """The step's tail against the machine's: ``steps`` control steps, each followed by a
    do-nothing spin as long as the step's median (timed the same way, in the same moments),
    the share of each slower than ``SLOW_US`` (percent) and their p99; then the median of
    ``cold_steps`` steps each after a sweep of ``COLD_BYTES`` (every cache cold, as after
    another process's time slice)."""
    fc, m, c = _controller(law, compiled)
    median_ns = int(_timed(lambda: fc.step(m, c), 1000)["median"] * 1e3)
    clock = time.perf_counter_ns

    def spin() -> None:
        t0 = clock()
        while clock() - t0 < median_ns:
            pass

    step_ns, spin_ns = np.empty(steps), np.empty(steps)
    for i in range(steps):
        t0 = clock()
        fc.step(m, c)
        t1 = clock()
        spin()
        step_ns[i], spin_ns[i] = t1 - t0, clock() - t1
    sweep = np.ones(COLD_BYTES // 8)
    cold_ns = np.empty(cold_steps)
    for i in range(cold_steps):
        sweep += 1.0
        t0 = clock()
        fc.step(m, c)
        cold_ns[i] = clock() - t0
    step_us, spin_us = np.sort(step_ns) / 1e3, np.sort(spin_ns) / 1e3
    p99 = min(steps - 1, int(0.99 * steps))  # as ``_timed``'s
    return {"step_median": float(step_us[steps // 2]), "step_p99": float(step_us[p99]),
            "step_slow_pct": float(100.0 * np.mean(step_us > SLOW_US)),
            "spin_p99": float(spin_us[p99]),
            "spin_slow_pct": float(100.0 * np.mean(spin_us > SLOW_US)),
            "cold_median": float(np.median(cold_ns) / 1e3), "steps": steps}
