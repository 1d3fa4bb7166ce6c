"""The fake vehicle's built-in attitude stabilizer (what ArduPlane's FBWA loops do for a pilot).

Pure math on an ``AircraftState``: no I/O, no clock, no pymavlink. One ``step`` per control
frame turns *demands* into absolute normalized ``Controls`` (signs of ``plant_bridge.aircraft``:
positive aileron rolls right, positive elevator pitches the nose up, positive rudder yaws the
nose right):

- roll: PI on bank-angle error with rate damping, around the plant's trim aileron;
- pitch: PI on pitch-angle error with rate damping and a turn term (the extra pitch rate a
  banked level turn needs, ``q = g/V tan(phi) sin(phi)``), around the trim elevator;
- yaw: turn coordination, rudder against sideslip and against the yaw rate that the bank
  does not explain (``r_turn = g/V tan(phi) cos(theta)``), a yaw damper that leaves the
  turn rate of a coordinated turn alone (plus any pilot rudder, as ArduPlane FBWA);
- throttle: PI holding the reference airspeed around the trim throttle.

When no pitch angle is demanded, the stabilizer holds the altitude it had when it took the
axis over (pitch demand from altitude and climb-rate errors, inside the pitch limits); when
disarmed the throttle is 0 (ArduPlane cuts the motor when disarmed) and the pitch demand holds
the reference airspeed instead, so a disarmed aircraft glides instead of stalling.

All surface gains are scaled by ``(V_ref / V)^2`` (dynamic-pressure scaling, clipped), so the
loop bandwidth stays about constant over the speed range, as ArduPlane's speed scaler does.
The default gains were tuned on JSBSim's c172p, J3Cub and F4N at their trim speeds
(tests/plant_bridge/test_stabilizer.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from plant_bridge.aircraft import AircraftState, Controls

GRAVITY_MPS2 = 9.80665


@dataclass(frozen=True)
class StabilizerGains:
    """Gains of the built-in stabilizer (normalized command per SI unit of error)."""

    roll_kp: float = 1.2  # per rad of bank error
    roll_ki: float = 0.2  # per rad s
    roll_kd: float = 0.25  # per rad/s of roll rate
    pitch_kp: float = 2.0  # per rad of pitch error
    pitch_ki: float = 0.6  # per rad s
    pitch_kd: float = 0.6  # per rad/s of pitch rate
    yaw_kr: float = 0.6  # rudder per rad/s of unexplained yaw rate
    yaw_kbeta: float = 0.8  # rudder per rad of sideslip
    speed_kp: float = 0.08  # throttle per m/s of airspeed error
    speed_ki: float = 0.02  # throttle per m
    alt_kp: float = 0.01  # rad of pitch demand per m of altitude error
    alt_kd: float = 0.04  # rad of pitch demand per m/s of climb-rate error
    speed_pitch_kp: float = 0.02  # rad of pitch demand per m/s (disarmed glide)
    integrator_limit: float = 0.3  # |I term| limit in normalized command
    scaler_limits: tuple[float, float] = (0.25, 4.0)


@dataclass(frozen=True)
class Demands:
    """What the stabilizer is asked to do this frame; ``None`` means "stabilizer's choice"."""

    roll_rad: float = 0.0
    pitch_rad: float | None = None
    throttle: float | None = None
    rudder_input: float = 0.0  # pilot rudder, added to the turn coordination (ArduPlane FBWA)
    armed: bool = True


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


class Stabilizer:
    """FBWA-like attitude stabilizer around a plant's trim.

    ``trim`` is the plant's trim ``Controls``; ``airspeed_ref_mps`` the airspeed to hold;
    ``pitch_trim_rad`` the pitch attitude of trimmed level flight; ``pitch_limits_rad`` the
    (min, max) pitch demand (ArduPlane LIM_PITCH_MIN/MAX).
    """

    def __init__(
        self,
        trim: Controls,
        airspeed_ref_mps: float,
        pitch_trim_rad: float,
        *,
        pitch_limits_rad: tuple[float, float] = (math.radians(-25.0), math.radians(20.0)),
        gains: StabilizerGains | None = None,
    ) -> None:
        if not (math.isfinite(airspeed_ref_mps) and airspeed_ref_mps > 0.0):
            raise ValueError(f"airspeed_ref_mps must be finite and > 0, got {airspeed_ref_mps}")
        self.trim = trim
        self.airspeed_ref_mps = float(airspeed_ref_mps)
        self.pitch_trim_rad = float(pitch_trim_rad)
        self.pitch_limits_rad = pitch_limits_rad
        self.gains = gains or StabilizerGains()
        self.alt_ref_m: float | None = None
        self._i_roll = 0.0
        self._i_pitch = 0.0
        self._i_speed = 0.0

    def reset(self) -> None:
        """Forget integrators and the held altitude (next step captures a new one)."""
        self._i_roll = self._i_pitch = self._i_speed = 0.0
        self.alt_ref_m = None

    def reset_roll(self) -> None:
        """Forget the roll integrator (the roll axis was flown by someone else)."""
        self._i_roll = 0.0

    def reset_pitch(self) -> None:
        """Forget the pitch integrator and the held altitude."""
        self._i_pitch = 0.0
        self.alt_ref_m = None

    def reset_speed(self) -> None:
        """Forget the airspeed integrator."""
        self._i_speed = 0.0

    def release_altitude(self) -> None:
        """Forget the held altitude: the next step without a pitch demand holds the current one."""
        self.alt_ref_m = None

    def _scaler(self, airspeed_mps: float) -> float:
        v = max(airspeed_mps, 1.0)
        lo, hi = self.gains.scaler_limits
        return _clip((self.airspeed_ref_mps / v) ** 2, lo, hi)

    def _integrate(self, value: float, rate: float, dt_s: float) -> float:
        lim = self.gains.integrator_limit
        return _clip(value + rate * dt_s, -lim, lim)

    def pitch_demand(self, s: AircraftState, d: Demands) -> float:
        """Pitch angle the stabilizer flies: the demanded one, or altitude/airspeed hold."""
        g = self.gains
        lo, hi = self.pitch_limits_rad
        if d.pitch_rad is not None:
            self.alt_ref_m = None
            return _clip(d.pitch_rad, lo, hi)
        if not d.armed:
            self.alt_ref_m = None
            e_v = s.airspeed_mps - self.airspeed_ref_mps
            theta = self.pitch_trim_rad + g.speed_pitch_kp * e_v
            return _clip(theta, lo, hi)
        if self.alt_ref_m is None:
            self.alt_ref_m = s.alt_msl_m
        e_h = self.alt_ref_m - s.alt_msl_m
        theta = self.pitch_trim_rad + g.alt_kp * e_h - g.alt_kd * s.climb_mps
        return _clip(theta, lo, hi)

    def step(self, s: AircraftState, d: Demands, dt_s: float) -> Controls:
        """One control frame: ``Controls`` for the demands ``d`` at state ``s``."""
        g = self.gains
        k = self._scaler(s.airspeed_mps)
        v = max(s.airspeed_mps, 1.0)
        phi, theta = s.roll_rad, s.pitch_rad

        # roll
        e_phi = _clip(d.roll_rad, -math.radians(80), math.radians(80)) - phi
        self._i_roll = self._integrate(self._i_roll, g.roll_ki * k * e_phi, dt_s)
        aileron = self.trim.aileron + k * (g.roll_kp * e_phi - g.roll_kd * s.p_rps) + self._i_roll

        # pitch (with the pitch rate a coordinated level turn needs)
        cphi = max(math.cos(phi), 0.2)
        q_turn = GRAVITY_MPS2 / v * math.sin(phi) ** 2 / cphi
        e_theta = self.pitch_demand(s, d) - theta
        self._i_pitch = self._integrate(self._i_pitch, g.pitch_ki * k * e_theta, dt_s)
        elevator = (
            self.trim.elevator
            + k * (g.pitch_kp * e_theta - g.pitch_kd * (s.q_rps - q_turn))
            + self._i_pitch
        )

        # yaw: coordinate the turn, damp the rest
        r_turn = GRAVITY_MPS2 / v * math.sin(phi) / cphi * math.cos(theta)
        rudder = (
            self.trim.rudder
            + k * (g.yaw_kbeta * s.beta_rad - g.yaw_kr * (s.r_rps - r_turn))
            + d.rudder_input
        )

        # throttle
        if not d.armed:
            throttle = 0.0
            self._i_speed = 0.0
        elif d.throttle is not None:
            throttle = d.throttle
        else:
            e_v = self.airspeed_ref_mps - s.airspeed_mps
            self._i_speed = self._integrate(self._i_speed, g.speed_ki * e_v, dt_s)
            throttle = self.trim.throttle + g.speed_kp * e_v + self._i_speed

        return Controls(
            aileron=_clip(aileron, -1.0, 1.0),
            elevator=_clip(elevator, -1.0, 1.0),
            rudder=_clip(rudder, -1.0, 1.0),
            throttle=_clip(throttle, 0.0, 1.0),
        )

