"""Calibrated <-> true airspeed (companion.airdata) against JSBSim's own air data."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from companion.airdata import calibrated_from_true, isa, true_from_calibrated
from plant_bridge.jsbsim_aircraft import JsbsimAircraft


@pytest.mark.parametrize(("aircraft", "cas", "alt"), [("c172p", 50.0, 1000.0),
                                                      ("F4N", 130.075, 7315.2)])
def test_true_airspeed_matches_jsbsim_at_trim(aircraft, cas, alt):
    truth = JsbsimAircraft(aircraft, airspeed_mps=cas, altitude_m=alt).truth()
    tas = true_from_calibrated(truth["airspeed_cas_mps"], truth["alt_msl_m"])
    # JSBSim's standard atmosphere and pitot model: measured 7e-6 (c172p) and 4e-4 (F4N);
    # asked 0.1 %, below the 2.7 % by which a density-ratio-only (EAS2TAS) conversion misses
    # on the F4N at Mach 0.6, so the compressible relation is what this checks
    assert tas == pytest.approx(truth["airspeed_tas_mps"], rel=1e-3)


def test_round_trip_and_sea_level():
    assert true_from_calibrated(40.0, 0.0) == pytest.approx(40.0, rel=1e-12)
    for v, h in ((25.0, 300.0), (186.0, 7315.2), (120.0, 15000.0)):
        assert true_from_calibrated(calibrated_from_true(v, h), h) == pytest.approx(v, rel=1e-10)
    t, p = isa(11000.0)
    assert t == pytest.approx(216.65) and p == pytest.approx(22632, rel=1e-3)


@pytest.mark.parametrize(("args", "needle"), [((math.nan, 100.0), "calibrated airspeed"),
                                              ((-1.0, 100.0), "calibrated airspeed"),
                                              ((50.0, 30000.0), "outside the ISA"),
                                              ((400.0, 10000.0), "Mach")])
def test_bad_input_is_a_clear_error(args, needle):
    with pytest.raises(ValueError, match=needle):
        true_from_calibrated(*args)


def test_telemetry_beyond_the_atmosphere_is_refused_by_the_controller_not_a_crash():
    from companion.cli import DESIGNS
    from companion.control.validation import NonFiniteError
    from companion.controller_config import load_controller
    from companion.core import Commands, FlightController, Measurement

    config = load_controller(DESIGNS / "c172p.toml")
    fc = FlightController(config)
    t, model = config.trim, config.longitudinal.model
    applied = {"aileron": t.aileron, "elevator": t.elevator, "rudder": t.rudder,
               "throttle": t.throttle}
    good = Measurement(roll=0.0, pitch=model.theta_rad, p=0.0, q=0.0, r=0.0, airspeed=50.0,
                       altitude=1000.0, climb=0.0, alpha=model.alpha_rad, beta=0.0,
                       applied=applied)
    fc.step(good, Commands(airspeed_mps=50.0, altitude_m=1000.0))
    with pytest.raises(NonFiniteError, match="air data out of range.*ISA"):
        fc.step(replace(good, altitude=1e6), Commands(airspeed_mps=50.0, altitude_m=1000.0))
