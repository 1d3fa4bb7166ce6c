"""The surface and throttle commands of one frame, from the mode, the RC input and the
stabilizer (ArduPlane's ``mode_fbwa.cpp`` and MANUAL passthrough)."""

from __future__ import annotations

import math

from plant_bridge.aircraft import AircraftState, Controls
from plant_bridge.modes import MODE_FBWA
from plant_bridge.params import ParamTable
from plant_bridge.stabilizer import Demands, Stabilizer

Inputs = dict[str, "float | None"]
"""Normalized RC input per function (ROLL, PITCH, THROTTLE, YAW); None: no override."""
_HOLD = {armed: Demands(armed=armed) for armed in (False, True)}
"""The stabilizer's own choice on every axis, disarmed and armed."""


def mode_controls(mode: int, armed: bool, norm: Inputs, p: ParamTable, st: Stabilizer,
                  state: AircraftState, dt_s: float) -> Controls:
    """FBWA: the inputs are bank and pitch demands (LIM_ROLL_CD, LIM_PITCH_MAX/MIN) for the
    stabilizer. MANUAL: overridden channels drive the surfaces, the stabilizer holds the rest.
    On the ground without a throttle input, or disarmed: throttle 0 (idle, as a pilot's stick at
    its bottom; the stabilizer's speed hold is for the air)."""
    if mode == MODE_FBWA:
        roll_dem = 0.0
        if norm["ROLL"] is not None:
            roll_dem = norm["ROLL"] * math.radians(p["LIM_ROLL_CD"] / 100.0)
        pitch_dem = None
        if norm["PITCH"] is not None:
            lim = p["LIM_PITCH_MAX"] if norm["PITCH"] > 0 else -p["LIM_PITCH_MIN"]
            pitch_dem = norm["PITCH"] * math.radians(lim / 100.0)
        d = Demands(roll_rad=roll_dem, pitch_rad=pitch_dem, throttle=norm["THROTTLE"],
                    rudder_input=norm["YAW"] or 0.0, armed=armed)
        out = st.step(state, d, dt_s)
    else:
        # no integrator wind-up on an axis the companion flies; the altitude to hold is the one
        # at the moment the stabilizer gets the pitch axis back
        for fn, reset in (("ROLL", st.reset_roll), ("PITCH", st.reset_pitch),
                          ("THROTTLE", st.reset_speed)):
            if norm[fn] is not None:
                reset()
        held = st.step(state, _HOLD[armed], dt_s)
        out = Controls(
            aileron=held.aileron if norm["ROLL"] is None else norm["ROLL"],
            elevator=held.elevator if norm["PITCH"] is None else norm["PITCH"],
            rudder=held.rudder if norm["YAW"] is None else norm["YAW"],
            throttle=held.throttle if norm["THROTTLE"] is None else norm["THROTTLE"],
        )
    if not armed or (state.on_ground and norm["THROTTLE"] is None):
        out = Controls(out.aileron, out.elevator, out.rudder, 0.0)
    return out
