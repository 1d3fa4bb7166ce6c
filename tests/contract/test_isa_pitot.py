"""Contract: airspeed on the wire. The fake vehicle reports JSBSim's calibrated airspeed in
VFR_HUD; the companion turns it into true airspeed with its own ISA (``companion.airdata``). The
two ISA copies must agree, and the companion's true airspeed must be the plant's (JSBSim's
``vt``). Each side keeps its own copy on purpose."""

from __future__ import annotations

import pytest

from companion import airdata as companion_air
from plant_bridge import airdata as vehicle_air
from plant_bridge.jsbsim_aircraft import JsbsimAircraft

REL = 2e-6
"""The two copies differ in the ISA pressure exponent: 5.25588 typed on the vehicle's side,
g0 / (R lapse) = 5.2558774 computed on the companion's; 2.6e-8 relative in the exponent moves the
calibrated airspeed by < 1e-6 relative below 20 km."""


@pytest.mark.parametrize("altitude_m", [0.0, 500.0, 1000.0, 3000.0, 7315.2, 11000.0, 15000.0])
@pytest.mark.parametrize("true_mps", [15.0, 50.0, 120.0, 186.0, 250.0])
def test_the_two_isa_copies_agree(true_mps, altitude_m):
    assert companion_air.calibrated_from_true(true_mps, altitude_m) == pytest.approx(
        vehicle_air.calibrated_from_true(true_mps, altitude_m), rel=REL)


@pytest.mark.parametrize("aircraft, cas_mps, altitude_m, rel", [
    ("c172p", 50.0, 1000.0, 2e-5),  # measured 7.5e-6
    ("c172p", 50.0, 100.0, 2e-5),
    ("F4N", 129.0, 7315.2, 1e-3),  # measured 4.3e-4 (the thesis F-4 case)
])
def test_the_companion_reads_the_plants_true_airspeed(aircraft, cas_mps, altitude_m, rel):
    """What VFR_HUD carries (JSBSim vc) converted by the companion = JSBSim's vt. JSBSim's own
    atmosphere and pitot model differ from the companion's ISA formulas (its static pressure is
    2.4e-5 above at 1 km), growing with altitude: the tolerance is stated per case."""
    plant = JsbsimAircraft(aircraft, airspeed_mps=cas_mps, altitude_m=altitude_m)
    reported = plant.state().airspeed_mps
    truth = plant.truth()
    assert reported == pytest.approx(cas_mps, rel=0.02)
    tas = companion_air.true_from_calibrated(reported, truth["alt_msl_m"])
    assert tas == pytest.approx(truth["airspeed_tas_mps"], rel=rel)
