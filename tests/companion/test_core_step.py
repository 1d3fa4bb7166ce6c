"""``FlightController.step``: the compiled and the reference controller each on its own path,
and air data the energy controller cannot use is a ``NonFiniteError`` on both (the loop
releases the channels on it; any other error would end the companion)."""

from __future__ import annotations

import pytest

from companion.cli import controller_path
from companion.control.validation import NonFiniteError
from companion.controller_config import load_controller
from companion.core import Commands, FlightController, Measurement


@pytest.fixture(scope="module")
def config():
    return load_controller(controller_path("c172p")).with_law("mrac")


def _measurement(config, airspeed: float) -> Measurement:
    t, model = config.trim, config.longitudinal.model
    return Measurement(roll=0.0, pitch=model.theta_rad, p=0.0, q=0.0, r=0.0, airspeed=airspeed,
                       altitude=model.altitude_m, climb=0.0, alpha=model.alpha_rad, beta=0.0,
                       applied={"aileron": t.aileron, "elevator": t.elevator,
                                "rudder": t.rudder, "throttle": t.throttle})


@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("airspeed, command", [(0.0, 50.0), (50.0, 0.0)])
def test_no_airspeed_is_a_non_finite_error_on_both_paths(config, compiled, airspeed, command):
    fc = FlightController(config, compiled=compiled)
    fc.step(_measurement(config, 50.0), Commands(airspeed_mps=50.0))  # flies
    with pytest.raises(NonFiniteError, match="true airspeed .* both must be positive"):
        fc.step(_measurement(config, airspeed), Commands(airspeed_mps=command))

