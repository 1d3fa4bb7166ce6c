"""The built-in stabilizer on real JSBSim aircraft at their trim speeds (no network)."""

from __future__ import annotations

import math

import pytest

from plant_bridge.aircraft import Controls
from plant_bridge.jsbsim_aircraft import JsbsimAircraft
from plant_bridge.stabilizer import Demands, Stabilizer

FRAME_S = 0.02  # 50 Hz control frames
CASES = [("c172p", 50.0, 1000.0), ("J3Cub", 30.0, 1000.0), ("F4N", 150.0, 3000.0)]


def fly(plant: JsbsimAircraft, control, seconds: float) -> list:  # noqa: ANN001
    """Run ``control(state) -> Controls`` at 50 Hz; return the states seen."""
    states = []
    per_frame = FRAME_S / plant.dt_s
    for k in range(int(round(seconds / FRAME_S))):
        s = plant.state()
        states.append(s)
        plant.set_controls(control(s))
        plant.step(round((k + 1) * per_frame) - round(k * per_frame))
    return states


@pytest.mark.parametrize("aircraft,airspeed,altitude", CASES)
def test_recovers_wings_level_from_an_upset(aircraft, airspeed, altitude):
    plant = JsbsimAircraft(aircraft, airspeed_mps=airspeed, altitude_m=altitude)
    s0 = plant.state()
    t = plant.trim
    upset = Controls(t.aileron + 0.3, t.elevator + 0.1, t.rudder, t.throttle)
    kicked = fly(plant, lambda s: upset, 1.0)[-1]
    assert abs(math.degrees(kicked.roll_rad)) > 10  # the upset is real
    stab = Stabilizer(plant.trim, s0.airspeed_mps, s0.pitch_rad)
    states = fly(plant, lambda s: stab.step(s, Demands(), FRAME_S), 15.0)
    end = states[-1]
    # bounded all along (never past 45 deg of bank), and settled after 15 s: wings level to 2 deg
    # (the integrator is still trimming the last fraction of a degree), the altitude held at the
    # one the stabilizer took over to 20 m, the trim airspeed to 2 m/s
    assert max(abs(math.degrees(s.roll_rad)) for s in states) < 45
    assert abs(math.degrees(end.roll_rad)) < 2.0
    assert abs(end.alt_msl_m - states[0].alt_msl_m) < 20.0
    assert abs(end.airspeed_mps - airspeed) < 2.0


def test_fbwa_bank_demand_is_tracked_in_a_coordinated_level_turn():
    plant = JsbsimAircraft("c172p", airspeed_mps=50.0, altitude_m=1000.0)
    s0 = plant.state()
    stab = Stabilizer(plant.trim, s0.airspeed_mps, s0.pitch_rad)
    states = fly(plant, lambda s: stab.step(s, Demands(roll_rad=math.radians(30)), FRAME_S), 10.0)
    last = states[-100:]  # the last 2 s
    # bank within 3 deg of the 30 deg demand, sideslip under 2 deg (turn coordination), altitude
    # within 30 m of the start (the pitch loop adds the pitch rate a level turn needs)
    assert all(abs(math.degrees(s.roll_rad) - 30.0) < 3.0 for s in last)
    assert all(abs(math.degrees(s.beta_rad)) < 2.0 for s in last)
    assert abs(last[-1].alt_msl_m - s0.alt_msl_m) < 30.0


def test_fbwa_pitch_demand_is_tracked():
    plant = JsbsimAircraft("c172p", airspeed_mps=50.0, altitude_m=1000.0)
    s0 = plant.state()
    stab = Stabilizer(plant.trim, s0.airspeed_mps, s0.pitch_rad)
    states = fly(plant, lambda s: stab.step(s, Demands(pitch_rad=math.radians(5)), FRAME_S), 6.0)
    # 5 deg nose up held to 1 deg over the last second, and the aircraft climbs
    assert all(abs(math.degrees(s.pitch_rad) - 5.0) < 1.0 for s in states[-50:])
    assert states[-1].climb_mps > 1.0


def test_disarmed_glide_keeps_flying_speed():
    plant = JsbsimAircraft("c172p", airspeed_mps=50.0, altitude_m=1000.0)
    s0 = plant.state()
    stab = Stabilizer(plant.trim, s0.airspeed_mps, s0.pitch_rad)
    outs = []

    def control(s):  # noqa: ANN001, ANN202
        outs.append(stab.step(s, Demands(armed=False), FRAME_S))
        return outs[-1]

    states = fly(plant, control, 20.0)
    # motor cut (ArduPlane disarmed), the pitch loop trades height for speed: airspeed stays
    # within 8 m/s of the reference (far from the ~25 m/s stall) and the aircraft descends
    assert all(o.throttle == 0.0 for o in outs)
    assert all(abs(s.airspeed_mps - 50.0) < 8.0 for s in states[-250:])
    assert states[-1].alt_msl_m < s0.alt_msl_m - 20.0


def test_bad_reference_is_refused():
    with pytest.raises(ValueError, match="airspeed_ref_mps"):
        Stabilizer(Controls(), 0.0, 0.0)
    with pytest.raises(ValueError, match="airspeed_ref_mps"):
        Stabilizer(Controls(), float("nan"), 0.0)
