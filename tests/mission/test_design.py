"""``mission design``: the c172p design from its JSBSim trim, its file, its errors; the shipped
designs load."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import StateSpace, lsim

import companion.controller_config
from companion.control.energy import AdaptiveEnergyController
from companion.controller_config import load_controller
from companion.lateral import augment
from mission.design import DesignError, add_design_parser, design_controller, eliminate_rpm

# Not mission.scenario.DESIGNS: under pytest ``tests/companion`` (no __init__.py, on sys.path
# through the rootdir conftest) makes ``companion`` a namespace package there, so
# importlib.resources.files("companion") points into tests/. The module's own file does not.
DESIGNS = Path(companion.controller_config.__file__).parent / "designs"


@pytest.fixture(scope="module")
def c172p():
    return design_controller("c172p", 50.0, 1000.0)


def test_reference_model_hurwitz_and_matching(c172p):
    d = c172p.lateral.design()
    A, B, E_r = augment(c172p.lateral.A_p, c172p.lateral.B_p)
    # matching condition A_r = A - B K holds to rounding; commands enter through E_r only
    np.testing.assert_allclose(d.A_r, A - B @ c172p.lateral.K, atol=1e-12)
    np.testing.assert_allclose(d.B_r, E_r, atol=1e-12)
    assert np.max(np.linalg.eigvals(d.A_r).real) < -0.1


def test_reference_bank_response_is_reasonable(c172p):
    """The reference model's 60 deg bank reversal: 10-90 % rise in 1-2.5 s (not sluggish, so
    that tracking it is a real test), overshoot under 5 %, sideslip under 0.5 deg, aileron
    under 0.8 of its travel (trim and part of an effectiveness loss need the rest)."""
    d = c172p.lateral.design()
    t = np.linspace(0.0, 12.0, 2401)
    r = np.zeros((t.size, 2))
    r[:, 1] = math.radians(60.0)
    _, y, _ = lsim(StateSpace(d.A_r, d.B_r, np.eye(6), np.zeros((6, 2))), r, t)
    phi = np.degrees(y[:, 3])
    rise = t[np.argmax(phi >= 54.0)] - t[np.argmax(phi >= 6.0)]
    assert 1.0 <= rise <= 2.5
    assert phi.max() <= 63.0
    assert np.degrees(np.abs(y[:, 0])).max() < 0.5
    u = -(c172p.lateral.K @ y.T).T
    assert np.abs(u[:, 0]).max() < 0.8


def test_longitudinal_model(c172p):
    m = c172p.longitudinal.model
    assert m.state_order == ("u", "w", "theta", "q", "h")
    # true airspeed: 50 m/s calibrated at 1000 m is 52.47 m/s true (JSBSim's vt)
    assert math.isclose(m.airspeed_mps, 52.47, rel_tol=1e-3)
    assert math.isclose(c172p.longitudinal.trim_airspeed_cas_mps, 50.0, rel_tol=1e-4)
    # c172p: ~850 kg, steady-state thrust per unit throttle ~4.3 kN (JSBSim's own two-trim
    # check gives 4.28 kN)
    assert 800 < m.mass_kg < 1100
    assert 3000 < m.thrust_per_throttle_n < 5500
    assert m.limits.delta_th_min == pytest.approx(-c172p.trim.throttle)
    AdaptiveEnergyController(m, c172p.longitudinal.params)  # the chapter 6 design accepts it


def test_rpm_residualized_when_coupled():
    """A toy model whose rpm state drives the speed: residualizing x_r' = 0 gives the
    steady-state gain (speed' = -x + 2 rpm, rpm' = -rpm + u: speed' = -x + 2 u)."""
    A = np.array([[-1.0, 2.0], [0.0, -1.0]])
    B = np.array([[0.0], [1.0]])
    A_r, B_r, names = eliminate_rpm(A, B, ["vt_mps", "rpm0_rpm"])
    assert names == ["vt_mps"]
    np.testing.assert_allclose(A_r, [[-1.0]])
    np.testing.assert_allclose(B_r, [[2.0]])


def test_file_round_trip_through_the_cli(c172p, tmp_path):
    parser = argparse.ArgumentParser(prog="mission")
    add_design_parser(parser.add_subparsers(dest="command", required=True))
    out = tmp_path / "c172p.toml"
    args = parser.parse_args(["design", "--aircraft", "c172p", "--airspeed-mps", "50",
                              "--altitude-m", "1000", "--out", str(out)])
    assert args.func(args) == 0
    assert out.read_text().startswith("# Controller for c172p")
    loaded = load_controller(out)
    np.testing.assert_array_equal(loaded.lateral.K, c172p.lateral.K)
    np.testing.assert_array_equal(loaded.longitudinal.model.A, c172p.longitudinal.model.A)
    assert loaded.trim == c172p.trim
    assert loaded.safety == c172p.safety
    assert loaded.commands == c172p.commands
    assert loaded.longitudinal.params == c172p.longitudinal.params


def test_bad_aircraft_name():
    with pytest.raises(ValueError, match="unknown JSBSim aircraft 'no_such_plane'"):
        design_controller("no_such_plane", 50.0, 1000.0)


def test_failed_trim_is_a_clear_error():
    # 200 m/s is far beyond what a c172p can hold level
    with pytest.raises(DesignError, match="cannot design 'c172p'.*no straight and level trim"):
        design_controller("c172p", 200.0, 1000.0)


def test_bad_law():
    with pytest.raises(DesignError, match="law must be one of"):
        design_controller("c172p", 50.0, 1000.0, law="pid")


@pytest.mark.parametrize("name, aircraft, airspeed", [("c172p.toml", "c172p", 50.0),
                                                      ("F4N.toml", "F4N", 130.075)])
def test_shipped_designs_load(name, aircraft, airspeed):
    config = load_controller(DESIGNS / name)
    assert config.aircraft == aircraft
    # designed on true airspeed; the trim the autopilot reports is the calibrated one asked
    assert config.longitudinal.trim_airspeed_cas_mps == pytest.approx(airspeed, rel=1e-3)
    assert config.longitudinal.model.airspeed_mps > airspeed * 1.04  # TAS above CAS aloft
    assert np.max(np.linalg.eigvals(config.lateral.design().A_r).real) < 0
    assert config.safety.engage_mode == 0
    assert (DESIGNS / name).read_text().startswith("# Controller for")


def test_a_new_design_applies_the_ocm_delay_rule(c172p):
    """nu by ``PITCH_RATE_SHARE`` (not PitchSASParams' default 5): the OCM's limiting
    pitch-rate gain at most that share of the inversion's K_sp,q, and the shipped c172p the
    same nu as a regenerated one."""
    from companion.control.energy.pitch_sas import design_pitch_sas, ocm_limit_gains
    from mission.design import PITCH_RATE_SHARE

    sas = c172p.longitudinal.params.sas
    design = design_pitch_sas(c172p.longitudinal.model, sas)
    share = ocm_limit_gains(design, sas.nu)[2] / design.K_sp[2]
    assert 0.8 * PITCH_RATE_SHARE < share <= PITCH_RATE_SHARE <= 0.5
    assert load_controller(DESIGNS / "c172p.toml").longitudinal.params.sas.nu == sas.nu
