"""The optimal control modification's implicit step (companion.control.energy.ocm) in closed
form against the vec-form linear system it solves."""

import numpy as np
import pytest

from companion.control.energy.ocm import OptimalControlModification


@pytest.mark.parametrize("s,m", [(6, 1), (6, 2)])
def test_closed_form_step_solves_the_implicit_equation(s, m):
    rng = np.random.default_rng(s + m)
    n = 3
    A_m = -np.diag(rng.uniform(1.0, 3.0, n))
    P, B = np.eye(n), rng.normal(size=(n, m))
    Gamma = np.diag(rng.uniform(0.5, 2.0, s))
    ocm = OptimalControlModification(P, A_m, B, Gamma, 5.0, s, 0.02, weight_bound=1e6)
    ocm.W_hat = rng.normal(size=(s, m))
    W, phi, e = ocm.W_hat.copy(), rng.normal(size=s), rng.normal(size=n)
    ocm.update(phi, e)
    # W+ - dt nu Gamma phi phi^T W+ M = W - dt Gamma phi e^T P B, as (s m) x (s m) in vec form
    X = 0.02 * 5.0 * np.outer(Gamma @ phi, phi)
    rhs = W - 0.02 * np.outer(Gamma @ phi, e @ P @ B)
    w = np.linalg.solve(np.eye(s * m) - np.kron(ocm.M.T, X), rhs.reshape(-1, order="F"))
    np.testing.assert_allclose(ocm.W_hat, w.reshape((s, m), order="F"), rtol=1e-12,
                               atol=1e-12)
