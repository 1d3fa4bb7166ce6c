"""Microseconds per ``step`` of CGMRAC (chapter 5) on the 5.6.1 and 5.6.2 example designs and on
a lateral-sized design (6 states, 2 inputs, phi = states + bias + 16 RBF, psi = bias + 16 RBF,
two decoupled third-order governors via ``BlockGovernor``), beside StandardMRAC on the
examples.

The law is fed recorded samples (x, r, u_applied) of its own closed loop, replayed in a
cycle, so that only the law's cost is measured (not the plant's).

    .venv/bin/python bench/bench_laws_ch5.py
    .venv/bin/pytest bench/bench_laws_ch5.py --benchmark-enable
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pytest

from companion.control.bases import BiasBasis, ConcatBasis, RBFBasis, grid_centers, states_rbf_bias
from companion.control.cg_mrac import CGMRAC, CGMRACGains
from companion.control.command_governor import BlockGovernor, GovernorBlock
from companion.control.design import Design
from companion.control.law import Law
from companion.control.projection import ProjectionBound
from mission.examples.cg_second_order import CGExample, second_order_example, square_command
from mission.examples.cg_third_order import third_order_example

DT = 0.01


def _example_samples(example: CGExample, seconds: float = 10.0):
    """(x, r, u_applied) of a CG-MRAC closed loop on the example plant."""
    law = example.make_law("cg_mrac")
    plant = example.system.plant(dt=example.dt)
    r_at = square_command(example)
    x, u_applied, samples = plant.x.copy(), np.zeros(1), []
    for k in range(int(seconds / example.dt)):
        r = np.array([r_at(k)])
        samples.append((x.copy(), r, u_applied.copy()))
        x = plant.step(law.step(x, r, u_applied))
        u_applied = plant.applied_mean
    return samples


def lateral_sized_law() -> CGMRAC:
    """6 states in two CCF chains of 3 (the CCF of 7.3.1 for 2 inputs and 6 states), A_r block
    diagonal, D = [e_1, e_4] (one unmatched channel per chain)."""
    n = 6
    A = np.zeros((n, n))
    A[0, 1] = A[1, 2] = A[3, 4] = A[4, 5] = 1.0
    A[2] = [1.0, -0.5, 0.3, 0.2, 0.1, 0.0]
    A[5] = [0.1, 0.0, 0.2, 0.5, -0.4, 0.6]
    B = np.zeros((n, 2))
    B[2, 0] = B[5, 1] = 1.0
    A_r = np.zeros((n, n))
    A_r[0, 1] = A_r[1, 2] = A_r[3, 4] = A_r[4, 5] = 1.0
    A_r[2, :3] = [-6.0, -11.0, -6.0]
    A_r[5, 3:] = [-8.0, -14.0, -7.0]
    B_r = np.zeros((n, 2))
    B_r[2, 0], B_r[5, 1] = 6.0, 8.0
    design = Design.from_reference(A, B, A_r, B_r, np.eye(n))
    D = np.zeros((n, 2))
    D[0, 0] = D[3, 1] = 1.0
    centers = grid_centers([-2.0] * 4, [2.0] * 4, 2)
    phi = states_rbf_bias(n, centers, 1.0, select=[0, 1, 3, 4])
    psi = ConcatBasis(BiasBasis(), RBFBasis(centers, 1.0, select=[0, 1, 3, 4]))
    k_l = 10.0
    governor = BlockGovernor(design.A_r, design.B_r, D,
                             [GovernorBlock((0, 1, 2), 0, 0), GovernorBlock((3, 4, 5), 1, 1)],
                             [(2.0, 5.0, 10.0)] * 2, 10.0, k_l, DT)
    gains = CGMRACGains(Gamma=1.0, Gamma_u=1.0, gamma_m=0.1, gamma_1=1.0, gamma_2=0.1,
                        mu_m=0.1, mu_1=1.0, omega_f=4.0, k_lambda=k_l,
                        W_u_bound=ProjectionBound(20.0, 1.0))
    return CGMRAC(design, phi, psi, governor, gains, DT, D=D)


def _lateral_samples(seconds: float = 10.0):
    t = np.arange(int(seconds / DT)) * DT
    freqs = np.array([0.7, 1.1, 1.9, 0.5, 1.3, 2.3])
    return [(0.3 * np.sin(freqs * tk), np.array([np.sign(np.sin(0.4 * tk)), 0.0]),
             0.1 * np.array([np.sin(tk), np.cos(tk)])) for tk in t]


def _stepper(law: Law, samples) -> Callable[[], np.ndarray]:
    state = {"k": 0}

    def step() -> np.ndarray:
        x, r, u = samples[state["k"] % len(samples)]
        state["k"] += 1
        return law.step(x, r, u)

    return step


CASES = {
    "cg_mrac_5.6.1": lambda: (second_order_example().make_law("cg_mrac"),
                              _example_samples(second_order_example())),
    "cg_mrac_5.6.2": lambda: (third_order_example().make_law("cg_mrac"),
                              _example_samples(third_order_example())),
    "cg_mrac_lateral_6x2": lambda: (lateral_sized_law(), _lateral_samples()),
    "mrac_5.6.1": lambda: (second_order_example().make_law("mrac"),
                           _example_samples(second_order_example())),
    "mrac_5.6.2": lambda: (third_order_example().make_law("mrac"),
                           _example_samples(third_order_example())),
}


@pytest.mark.parametrize("case", list(CASES))
def test_step_cost(benchmark, case):
    law, samples = CASES[case]()
    step = _stepper(law, samples)
    step()  # the first call initializes
    benchmark(step)
    if benchmark.stats is not None:
        st = benchmark.stats.stats
        print(f"\n{case}: {st.min * 1e6:.1f} us per step (min; median {st.median * 1e6:.1f})")


def main(batches: int = 7, per_batch: int = 400) -> None:
    """Best of ``batches`` batches (the machine may be shared: the minimum is the law's cost)."""
    for case, make in CASES.items():
        law, samples = make()
        step = _stepper(law, samples)
        step()
        best = np.inf
        for _ in range(batches):
            t0 = time.perf_counter()
            for _ in range(per_batch):
                step()
            best = min(best, (time.perf_counter() - t0) / per_batch)
        print(f"{case:22s} {1e6 * best:8.1f} us per step (best of {batches} x {per_batch})")


if __name__ == "__main__":
    main()
