"""Microseconds per step of the chapter-4 laws (CMRACLambda, IRCMRAC).

Run: ``.venv/bin/pytest bench/bench_laws_ch4.py --benchmark-enable`` (add ``-s`` to see the
printed per-step figures). Two sizes: the roll of 4.3.1 (1 state, Phi of 5) and a
lateral-sized design (6 states, 2 inputs, 2 commands, states + bias + 16 RBF basis: an
aggregated phi of 31 and Theta of 33 x 2, so the Theta step is a 33 x 33 SPD solve).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from companion.control.bases import grid_centers, states_rbf_bias
from companion.control.design import Design, lqr
from companion.control.registry import build_law
from mission.examples.roll_lambda import DT, RollBasis, roll_design


def lateral_design() -> Design:
    """A 6-state, 2-input lateral-like model (beta, p, r, phi and two integrators), LQR."""
    A = np.array([
        [-0.20, 0.05, -0.99, 0.05, 0.0, 0.0],
        [-8.00, -2.50, 0.80, 0.00, 0.0, 0.0],
        [3.00, -0.10, -0.40, 0.00, 0.0, 0.0],
        [0.00, 1.00, 0.05, 0.00, 0.0, 0.0],
        [-1.00, 0.00, 0.00, 0.00, 0.0, 0.0],
        [0.00, 0.00, 0.00, -1.00, 0.0, 0.0],
    ])
    B = np.array([[0.0, 0.03], [12.0, 1.5], [-0.5, -3.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    K = lqr(A, B, np.eye(6), np.eye(2))
    E_r = np.zeros((6, 2))
    E_r[4, 0] = E_r[5, 1] = 1.0
    return Design(A, B, K_x=K, K_r=np.zeros((2, 2)), Q=np.eye(6), E_r=E_r)


def lateral_basis():
    return states_rbf_bias(6, grid_centers([-2] * 4, [2] * 4, 2), 1.0, select=[0, 1, 2, 3])


def _cases():
    return {
        "roll": (roll_design, RollBasis),
        "lateral": (lateral_design, lateral_basis),
    }


def _stepper(law, n: int, m: int, q: int):
    rng = np.random.default_rng(1)
    xs = itertools.cycle(list(0.3 * rng.normal(size=(200, n))))
    r = 0.2 * np.ones(q)
    u = np.zeros(m)
    law.step(next(xs), r, u)

    def one_step():
        nonlocal u
        u = law.step(next(xs), r, 0.9 * u)

    return one_step


@pytest.mark.parametrize("size", ["roll", "lateral"])
@pytest.mark.parametrize("law_name", ["cmrac_lambda", "ir_cmrac"])
def test_step_time(benchmark, law_name: str, size: str) -> None:
    make_design, make_basis = _cases()[size]
    design, basis = make_design(), make_basis()
    law = build_law(law_name, design, basis, DT)
    benchmark(_stepper(law, design.n, design.m, design.q))
    if benchmark.stats is not None:
        st = benchmark.stats.stats
        print(f"\n{law_name} on {size} (phi {law.regressor.size}): mean {st.mean * 1e6:.1f}, "
              f"median {st.median * 1e6:.1f}, min {st.min * 1e6:.1f} us/step")
        assert np.all(np.isfinite(law.W_hat))
