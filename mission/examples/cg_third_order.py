"""5.6.2: CG-MRAC on the third-order system with matched and unmatched uncertainty.

Thesis numbers: K_x = [12.2 16.2 7.6], K_r = 10.2 (A_r = A - B K_x, B_r = B K_r),
k_lambda = 25, Gamma = Gamma_u = 1, Gamma_0 = 2, Gamma_1 = 5, Gamma_2 = 10,
gamma_2 = gamma_m = mu_m = 0.1, gamma_1 = mu_1 = 1, omega_f = 4, Gamma_f = 10, 100 Hz,
psi = bias + 37 Gaussian kernels of width 0.3 over [-5, 5]^3.

Choices where the text is silent: the command (not described for 5.6.2: the 5.6.1 one is
used, a unit square wave of period 20 s through a 1 rad/s filter, 60 s), Q = I, the
projection bound of W_u_hat (20, epsilon 1), and the RBF centers: 37 kernels cannot form a
grid in 3D and Fig 5.10 shows them in 1D, so they lie on the box diagonal t_i [1, 1, 1]
(see ``cg_second_order``). The text says the nominal law and standard MRAC are unstable
"as in the 2nd order example" without figures; they are run here for comparison.
D = [1, 0, 0]^T has d_2 = 0, against 5.5.2's d_i != 0; the governor does not divide by d_i.
"""

from __future__ import annotations

import numpy as np

from companion.control.bases import FunctionBasis
from companion.control.cg_mrac import CGMRACGains
from companion.control.design import Design
from companion.control.projection import ProjectionBound
from mission.examples.cg_second_order import CGExample, diagonal_rbf_bias, run_example
from mission.examples.context import ExampleContext, ExampleResult
from plant_bridge.thesis_plants.unmatched import third_order_system

KEY = "cg_third_order"


def third_order_example() -> CGExample:
    """5.6.2 with the thesis's numbers and the choices in the module docstring."""
    system = third_order_system()
    design = Design(system.A, system.B, np.array([[12.2, 16.2, 7.6]]), np.array([[10.2]]),
                    np.eye(3))
    phi = FunctionBasis([lambda x: 1.0, lambda x: x[0] * x[1], lambda x: x[1] ** 2,
                         lambda x: x[0] ** 3, lambda x: x[1] * x[2] ** 2],
                        names=list(system.phi_names))
    gains = CGMRACGains(Gamma=1.0, Gamma_u=1.0, gamma_m=0.1, gamma_1=1.0, gamma_2=0.1,
                        mu_m=0.1, mu_1=1.0, omega_f=4.0, k_lambda=25.0,
                        W_u_bound=ProjectionBound(20.0, 1.0))
    return CGExample(
        key=KEY, title="5.6.2 third-order system", system=system, design=design, phi=phi,
        psi=diagonal_rbf_bias(-5.0, 5.0, 37, 3, 0.3), gains=gains,
        governor_gammas=(2.0, 5.0, 10.0), Gamma_f=10.0,
        notes={"command": "not described for 5.6.2: the 5.6.1 command is used",
               "d_2": "D = [1 0 0]^T has d_2 = 0 (5.5.2 asks d_i != 0): no division by d_i"})


def run(ctx: ExampleContext) -> ExampleResult:
    return run_example(ctx, third_order_example(), "CG-MRAC, third-order system (5.6.2)")
