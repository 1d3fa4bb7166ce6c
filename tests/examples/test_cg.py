"""5.6.1 and 5.6.2, short versions of ``mission reproduce --only cg-second-order
cg-third-order`` (same code, 24 s instead of 60 s: the first command reversal at 10 s is
where the nominal law and standard MRAC leave, and a second one at 20 s).

Claim (INDEX.md): both plants are unstable with the nominal law and with standard MRAC, and
bounded with CG-MRAC, x1 following x_r1.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mission.examples.cg_second_order import CGExample, run_example, second_order_example
from mission.examples.cg_third_order import third_order_example
from mission.examples.context import ExampleContext
from plant_bridge.thesis_plants.unmatched import second_order_system, third_order_system

HORIZON_S = 24.0

# Bounds for CG-MRAC, with what the 24 s runs measure (the 60 s runs give the same peaks:
# they occur at the first reversals). Margins cover small numerical differences, not
# behaviour: a law that loses x1 (nominal, MRAC) fails them by orders of magnitude.
BOUNDS = {
    # max |x|: 1.0007 / 1.035 (the command is +-1)
    "max_abs_x": {"cg_second_order": 1.1, "cg_third_order": 1.15},
    # max |x1 - x_r1|: 0.081 / 0.196
    "max_abs_e_x1": {"cg_second_order": 0.12, "cg_third_order": 0.25},
    # max |e| = |x_m - x|: 0.055 / 0.035 (Theorem 5.1: e is UUB, k_lambda shrinks it)
    "max_abs_e": {"cg_second_order": 0.08, "cg_third_order": 0.06},
    # RMS of W_u_hat^T psi - Delta_u after 5 s: 0.129 / 0.092 (|Delta_u| up to 0.54 / 0.31)
    "rms_unmatched_error": {"cg_second_order": 0.18, "cg_third_order": 0.13},
}


@pytest.fixture(scope="module", params=["second", "third"])
def outcome(request, tmp_path_factory):
    example: CGExample = (second_order_example() if request.param == "second"
                          else third_order_example())
    example = dataclasses.replace(example, t_final=HORIZON_S)
    out = tmp_path_factory.mktemp(example.key)
    lines: list[str] = []
    ctx = ExampleContext(example.key, out, lines.append)
    import matplotlib

    matplotlib.use("Agg")
    return example, run_example(ctx, example, "section"), lines


def test_nominal_and_standard_mrac_diverge(outcome):
    example, result, _ = outcome
    for law in ("nominal", "mrac"):
        assert result.figures["max_abs_x"][law] == math.inf, law
        # they leave after the command reverses at 10 s (measured 13.0-13.3 s and 17.3-17.8 s)
        assert 10.0 < result.figures["diverged_at_s"][law] < HORIZON_S, law


def test_cg_mrac_keeps_states_bounded_and_x1_on_x_r1(outcome):
    example, result, _ = outcome
    cg = result.figures["cg_mrac"]
    assert result.figures["diverged_at_s"]["cg_mrac"] is None
    assert result.figures["max_abs_x"]["cg_mrac"] < BOUNDS["max_abs_x"][example.key]
    for name in ("max_abs_e_x1", "max_abs_e", "rms_unmatched_error"):
        assert cg[name] < BOUNDS[name][example.key], name


def test_example_writes_plots_report_and_progress(outcome):
    example, result, lines = outcome
    assert len(result.plots) == 4
    for path in result.plots:
        assert path.exists() and path.stat().st_size > 10_000, path
    assert "| cg_mrac |" in result.report_md and "diverged" in result.report_md
    assert [line.split(":")[0] for line in lines] == ["nominal", "mrac", "cg_mrac"]
    assert "max_abs_x" in result.how


@pytest.mark.parametrize("system", [second_order_system(), third_order_system()])
def test_plant_is_eq_5_1_as_printed(system):
    """The scalar right-hand side equals A x + B (u + W^T phi) + D Delta_u (1e-12), and
    D is in the left null space of B (5.1)."""
    rng = np.random.default_rng(3)
    np.testing.assert_allclose(system.B.T @ system.D, 0.0)
    for _ in range(20):
        x, u = rng.normal(size=system.n) * 2, rng.normal(size=1)
        np.testing.assert_allclose(system.dynamics(0.0, x, u),
                                   system.matrix_dynamics(0.0, x, u), atol=1e-12)


def test_plant_rejects_bad_initial_state_and_reports_overflow():
    system = second_order_system()
    with pytest.raises(ValueError, match="x0 must be 2 finite numbers"):
        system.plant(x0=np.array([0.0, np.nan]))
    with pytest.raises(FloatingPointError, match="diverged"):
        system.dynamics(0.0, np.array([1e200, 0.0]), np.zeros(1))
