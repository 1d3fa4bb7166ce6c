"""Chapter 6 controller: parameter checks and the design functions (no simulation)."""

import math

import numpy as np
import pytest

from companion.control.energy import (
    AdaptiveEnergyController,
    AirframeModel,
    ControllerParams,
    EnergyParams,
    FlightPathParams,
    Limits,
    PitchSASParams,
)
from companion.control.energy.flight_path import gamma_over_theta_cmd
from companion.control.energy.ocm import OptimalControlModification

# the linear model printed in 6.4, ordering [u, theta, w, q, h]
A = np.array([[-0.005, -9.696, 0.378, -4.384, 0], [0, 0, 0, 1.0, 0],
              [-0.531, -1.471, -1.120, 28.884, 0], [0.071, 0, -0.418, -1.329, 0],
              [0.150, 28.0, -0.989, 0, 0]])
B = np.array([[4.91, -0.33], [0, 0], [0, -0.05], [-0.64, 14.41], [0, 0]])
ORDER = ("u", "theta", "w", "q", "h")


def model(**kw) -> AirframeModel:
    args = dict(A=A, B=B, state_order=ORDER, airspeed_mps=28.0, alpha_rad=0.149,
                theta_rad=0.149, altitude_m=4572.0, mass_kg=101.9, thrust_per_throttle_n=500.0)
    args.update(kw)
    return AirframeModel(**args)


@pytest.mark.parametrize("kw, name", [
    (dict(mass_kg=-5.0), "mass_kg"),
    (dict(mass_kg=float("nan")), "mass_kg"),
    (dict(airspeed_mps=0.0), "airspeed_mps"),
    (dict(thrust_per_throttle_n=0.0), "thrust_per_throttle_n"),
    (dict(state_order=("u", "theta", "x", "q", "h")), "state_order"),
])
def test_bad_airframe_parameters_name_the_parameter(kw, name):
    with pytest.raises(ValueError, match=name):
        model(**kw)


@pytest.mark.parametrize("make, name", [
    (lambda: EnergyParams(omega_H=0.0, omega_L=0.0), "omega_H"),
    (lambda: EnergyParams(omega_H=1.0, omega_L=0.5), "omega_L"),
    (lambda: EnergyParams(K_z=(0.1, -1.0)), r"K_z\[1\]"),
    (lambda: PitchSASParams(omega_sp_d=-1.0), "omega_sp_d"),
    (lambda: PitchSASParams(zeta_sp_d=0.0), "zeta_sp_d"),
    (lambda: FlightPathParams(omega_gamma=float("inf")), "omega_gamma"),
    (lambda: Limits(delta_th_min=0.2, delta_th_max=0.1), "delta_th_min"),
    (lambda: ControllerParams(flight_path=FlightPathParams(omega_gamma=5.0)), "omega_gamma"),
    (lambda: ControllerParams(energy=EnergyParams(omega_H=2.0, omega_L=2.0)), "omega_H"),
])
def test_bad_controller_parameters_name_the_parameter(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_unequal_bandwidths_accepted_with_a_reason():
    p = EnergyParams(omega_H=1.0, omega_L=0.9, unequal_bandwidth_reason="slow engine")
    assert p.omega_L == 0.9


def test_sas_slower_than_airframe_short_period_is_refused():
    # the airframe's short period is ~3.8 rad/s; 3 rad/s would not damp it (6.3.1.1)
    params = ControllerParams(sas=PitchSASParams(omega_sp_d=3.0),
                              flight_path=FlightPathParams(omega_gamma=1.0),
                              energy=EnergyParams(omega_H=0.3, omega_L=0.3))
    with pytest.raises(ValueError, match="omega_sp_d"):
        AdaptiveEnergyController(model(), params)


def test_inner_design_meets_the_matching_condition_and_eq_6_2():
    c = AdaptiveEnergyController(model())
    d = c.sas_design
    w, z = d.omega_sp_d, d.zeta_sp_d
    # rows theta, q of A_sp,d are Eq 6.3's (exactly, the inversion cancels the airframe)
    np.testing.assert_allclose(d.A_sp_d[1:], [[0, 0, 1], [0, -w * w, -2 * z * w]], atol=1e-9)
    np.testing.assert_allclose(d.B_sp_d[1:, 0], [0, w * w], atol=1e-9)
    np.testing.assert_allclose(d.A_sp_d, d.A_sp - d.B_sp @ d.K_sp[None, :], atol=1e-12)
    # P_2 is the least-squares solution of Eq 6.12 (B_2 P_2 B_2^T closest to P)
    assert d.P_2[0, 0] > 0
    # B_2u is orthogonal to the body-model elevator column (Eq 6.5)
    np.testing.assert_allclose(d.B[:, 1] @ d.B_2u, 0.0, atol=1e-12)


def test_flight_path_pi_zero_cancels_the_slow_pole_and_crosses_over_at_omega_gamma():
    c = AdaptiveEnergyController(model())
    g = c.fp_gains
    assert g.K_i / g.K_p == pytest.approx(-g.slow_pole)
    jw = 1j * g.omega_gamma
    loop = (g.K_p + g.K_i / jw) * gamma_over_theta_cmd(c.sas_design, jw)
    assert abs(loop) == pytest.approx(1.0, rel=1e-9)
    # slow pole is the path lag of the airframe, about -Z_alpha ~ 1.1..1.3 rad/s
    assert -1.4 < g.slow_pole < -1.0


def test_outer_design_matches_eq_6_16_to_6_18():
    m = model()
    c = AdaptiveEnergyController(m)
    o = c.outer_design
    V0, k = m.airspeed_mps, m.k_th
    np.testing.assert_allclose(o.B_out, [[k * V0, 0], [k * V0, -2 * V0]])
    np.testing.assert_allclose(o.A_out - o.B_out @ o.K_x, o.A_r, atol=1e-12)
    np.testing.assert_allclose(o.B_out @ o.K_r, o.B_r, atol=1e-12)
    np.testing.assert_allclose(o.K_iz, np.linalg.pinv(o.P_out @ o.B_out)
                               @ np.diag(c.params.energy.K_z), atol=1e-12)
    # equal bandwidths: the flight-path command answers the altitude error only
    # (dgamma = omega (e_H - e_L) / (2 V0) = omega e_h / V0)
    e_h = 3.0
    dgamma = (o.K_x @ -np.array([-e_h, e_h]))[1]
    assert dgamma == pytest.approx(o.omega_H * e_h / V0)
    assert k == pytest.approx(500.0 / (101.9 * 9.80665))


def test_optimal_control_modification_damps_the_weights():
    # with e = 0 the modification alone must pull the weights to zero, monotonically,
    # even at a gain where an explicit step would overshoot (implicit damping term)
    c = AdaptiveEnergyController(model())
    d = c.sas_design
    ocm = OptimalControlModification(d.P, d.A_m, d.B_2, 1e4, 1.0, 2, 0.01, 100.0)
    ocm.W_hat[:] = 1.0
    norms = []
    for _ in range(50):
        ocm.update(np.array([1.0, 1.0]), np.zeros(3))
        norms.append(np.linalg.norm(ocm.W_hat))
    assert np.all(np.diff(norms) <= 1e-12) and norms[-1] < 0.5
    assert np.all(np.linalg.eigvalsh(0.5 * (ocm.M + ocm.M.T)) < 0)


def test_non_finite_telemetry_is_refused():
    from companion.control.energy import LongitudinalInputs
    from companion.control.validation import NonFiniteError
    c = AdaptiveEnergyController(model())
    bad = LongitudinalInputs(28.0, 4572.0, 0.0, math.nan, 0.0, 0.149, 0.0, 0.0, 28.0, 4572.0)
    with pytest.raises(NonFiniteError, match="pitch_rad"):
        c.step(bad)


def test_outer_gain_rule_round_trips_and_matches_the_bias_weight_lag():
    from companion.control.energy import outer_adaptation_figures, outer_gains_for

    c = AdaptiveEnergyController(model())
    d, e = c.outer_design, c.params.energy
    fig = outer_adaptation_figures(d, e.gamma_o, e.nu_o)
    # the corner is gamma_o nu_o |M| of the element's own M (OCM), for the throttle column
    assert fig["ocm_corner_rps"] == pytest.approx(e.gamma_o * e.nu_o * abs(c.energy.ocm.M[0, 0]))
    # the defaults put the corner at about ten times omega_H (EnergyParams' rule; within 2x)
    assert 5.0 * e.omega_H < fig["ocm_corner_rps"] < 20.0 * e.omega_H
    g, n = outer_gains_for(d, fig["rate_rps"], fig["ocm_corner_rps"])
    assert (g, n) == (pytest.approx(e.gamma_o), pytest.approx(e.nu_o))
    with pytest.raises(ValueError, match="corner_rps"):
        outer_gains_for(d, 1.0, 0.0)
    with pytest.raises(ValueError, match="rate_rps"):
        outer_gains_for(d, -1.0, 1.0)


def test_shipped_c172p_ocm_pitch_rate_gain_is_at_most_half_the_inversions():
    """The delay rule of PitchSASParams: the OCM element's limiting pitch-rate gain."""
    from pathlib import Path

    from companion.control.energy.pitch_sas import design_pitch_sas, ocm_limit_gains
    from companion.controller_config import load_controller

    cfg = load_controller(Path(__file__).resolve().parents[2] / "companion" / "designs"
                          / "c172p.toml")
    sas = cfg.longitudinal.params.sas
    design = design_pitch_sas(cfg.longitudinal.model, sas)
    assert ocm_limit_gains(design, sas.nu)[2] <= 0.5 * design.K_sp[2]
