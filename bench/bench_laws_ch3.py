"""Microseconds per ``law.step`` of the chapter 2-3 laws (nominal, MRAC, CMRAC, IR-MRAC).

Run: ``.venv/bin/pytest bench/bench_laws_ch3.py --benchmark-enable``.
Two sizes: the wing rock of 3.4 (n=2, m=1, s=5) and a lateral-sized design (n=6, m=2,
basis = 6 states + bias + 16 RBF over 4 of the states, s=23, as 3.5.2). Each step is fed the
next sample of a recorded closed-loop trajectory, so the law does its real work (filters,
the IR-MRAC solve) on realistic numbers. Only the law is timed, not the plant.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from companion.control.bases import grid_centers, states_rbf_bias
from companion.control.cmrac import CMRACGains
from companion.control.design import Design, lqr
from companion.control.ir_mrac import IRMRACGains
from companion.control.mrac import MRACGains
from companion.control.registry import build_law
from mission.examples import wing_rock as wing_rock_example

LAWS = ("nominal", "mrac", "cmrac", "ir_mrac")


def _wing_rock_samples() -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    run = wing_rock_example.simulate("ir_mrac", 20.0)
    return list(zip(run.x, run.r, run.u_applied, strict=True))


def _lateral_design() -> tuple[Design, object]:
    rng = np.random.default_rng(7)
    A = rng.normal(scale=0.5, size=(6, 6)) - np.eye(6)
    B = rng.normal(size=(6, 2))
    K_x = lqr(A, B, np.eye(6), np.eye(2))
    design = Design(A, B, K_x, np.eye(2), np.eye(6))
    basis = states_rbf_bias(6, grid_centers([-2.0] * 4, [2.0] * 4, 2), 1.0, select=[0, 1, 2, 3])
    return design, basis


def _lateral_samples() -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    t = np.arange(2000) * 0.01
    x = np.column_stack([np.sin((0.3 + 0.2 * i) * t + i) for i in range(6)])
    r = np.column_stack([np.sign(np.sin(0.5 * t)), 0.5 * np.sin(0.7 * t)])
    u = np.column_stack([np.cos(0.9 * t), np.sin(1.1 * t)])
    return list(zip(x, r, u, strict=True))


def _make(name: str, case: str):
    if case == "wing_rock":
        return wing_rock_example.make_law(name)
    design, basis = _lateral_design()
    dt = 0.01
    gains = {"mrac": MRACGains(10.0), "cmrac": CMRACGains(10.0, 1.0, 8.0),
             "ir_mrac": IRMRACGains(10.0, 1.0, 40.0, 20.0, 8.0)}
    return build_law(name, design, basis, dt, gains.get(name))


@pytest.mark.parametrize("case", ["wing_rock", "lateral"])
@pytest.mark.parametrize("name", LAWS)
def test_step_time(benchmark, name: str, case: str) -> None:
    samples = _wing_rock_samples() if case == "wing_rock" else _lateral_samples()
    law = _make(name, case)
    feed = itertools.cycle(samples)
    law.step(*next(feed))

    def one_step() -> np.ndarray:
        return law.step(*next(feed))

    benchmark.pedantic(one_step, rounds=2000, iterations=1, warmup_rounds=100)
    stats = getattr(benchmark, "stats", None)
    if stats is not None and getattr(stats, "stats", None) is not None:
        print(f"\n{case:9s} {name:8s} {stats.stats.mean * 1e6:8.1f} us/step "
              f"(median {stats.stats.median * 1e6:.1f})")
