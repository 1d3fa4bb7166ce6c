"""The chapter 6 controller on the printed linear model of 6.4 (its design input), with the
linear part of Eq 6.20 added to the plant: independent of the nonlinear UAV plant."""

import math

import numpy as np
import pytest
import scipy.linalg as sla

from companion.control.energy import (
    AdaptiveEnergyController,
    AirframeModel,
    ControllerParams,
    ControllerSwitches,
    Limits,
    LongitudinalInputs,
)
from plant_bridge.thesis_plants.uav_longitudinal import PRINTED_A, PRINTED_B

A, B = PRINTED_A, PRINTED_B  # the linear model printed in 6.4, order [u, theta, w, q, h]
V0, ALPHA0, H0, DT = 28.0, 0.149, 4572.0, 0.01
U0, W0 = V0 * math.cos(ALPHA0), V0 * math.sin(ALPHA0)


def model() -> AirframeModel:
    return AirframeModel(A=A, B=B, state_order=("u", "theta", "w", "q", "h"), airspeed_mps=V0,
                         alpha_rad=ALPHA0, theta_rad=ALPHA0, altitude_m=H0, mass_kg=101.9,
                         thrust_per_throttle_n=500.0,
                         limits=Limits(delta_th_min=-1, delta_th_max=1, delta_e_min=-0.5,
                                       delta_e_max=0.5))


def uncertainty_matrix() -> tuple[np.ndarray, np.ndarray]:
    """Linear part of Eq 6.20 on x = [u, theta, w, q, h] (dalpha = (u0 dw - w0 du) / V0^2):
    returns (K, d) with Delta(x) = K x + d."""
    b = (0.016, 1.3, -1.2, 1.3, 4.1, -0.08, 0.12)
    dalpha = np.array([-W0, 0, U0, 0, 0]) / V0**2
    K = np.zeros((2, 5))
    K[0, 3], K[0, 0] = b[5], b[6]
    K[1, 3], K[1, 1] = b[1], b[2]
    K[1] += b[3] * dalpha
    return K, np.array([0.0, b[0]])


def fly(switches: ControllerSwitches, uncertain: bool, dV: float, dh: float,
        T: float = 40.0) -> dict:
    K, d = uncertainty_matrix() if uncertain else (np.zeros((2, 5)), np.zeros(2))
    A_t = A + B @ K
    n = 5
    M = np.zeros((n + 2, n + 2))
    M[:n, :n], M[:n, n:] = A_t, B
    Md = sla.expm(M * DT)
    Ad, Bd = Md[:n, :n], Md[:n, n:]
    ctrl = AdaptiveEnergyController(model(), ControllerParams(switches=switches))
    x, u = np.zeros(5), np.zeros(2)
    hist = {"V": [], "h": [], "diverged": False}
    for k in range(int(T / DT)):
        t = k * DT
        du, th, dw, q, h = x
        uu, ww = U0 + du, W0 + dw
        V = math.hypot(uu, ww)
        if not (abs(V - V0) < 15 and abs(h) < 300 and abs(th) < 1.0):
            hist["diverged"] = True
            break
        step = t >= 5.0
        out = ctrl.step(LongitudinalInputs(
            V, H0 + h, float(A[4] @ x), ALPHA0 + th, q, math.atan2(ww, uu), u[0], u[1],
            V0 + (dV if step else 0.0), H0 + (dh if step else 0.0)))
        u = np.array([out.throttle, out.elevator])
        x = Ad @ x + Bd @ (u + d)
        hist["V"].append(V - V0)
        hist["h"].append(h)
    return hist


NOMINAL = ControllerSwitches(False, False)
ADAPTIVE = ControllerSwitches(True, True)


@pytest.mark.parametrize("dV, dh", [(2.0, 0.0), (0.0, 10.0)])
def test_nominal_loops_track_on_the_linear_model(dV, dh):
    r = fly(NOMINAL, False, dV, dh)
    # within 2 % of the step at the end (20 s after the command ramps end)
    assert not r["diverged"]
    assert abs(r["V"][-1] - dV) < 0.04 and abs(r["h"][-1] - dh) < 0.2


def test_linear_eq_6_20_destabilizes_the_nominal_loops_and_adaptation_recovers():
    assert fly(NOMINAL, True, 2.0, 10.0, T=10.0)["diverged"]
    r = fly(ADAPTIVE, True, 2.0, 10.0)
    assert not r["diverged"]
    # 5 % of the steps at the end
    assert abs(r["V"][-1] - 2.0) < 0.1 and abs(r["h"][-1] - 10.0) < 0.5
