"""The gate between telemetry and the laws: one implausible sample never reaches a law.

The rule, per ATTITUDE sample (the frame's clock and the lateral state):

1. Physical bounds: |roll| <= pi, |pitch| <= pi/2, |p|, |q|, |r| <= ``MAX_RATE_RPS``
   (4 rad/s, 230 deg/s: beyond what a fixed-wing aircraft of this class rotates at).
2. Change against the last accepted sample, ``dt`` apart on the vehicle's clock, measured
   against the design's prediction: p and r are predicted by the lateral model
   ``x_dot = A_p x + B_p (u - u_trim)`` (x = beta, p, r, phi; u the applied aileron and
   rudder), q by holding it; a rate may differ from its prediction by at most
   ``MAX_ACCEL_RPS2 * dt + RATE_NOISE_RPS`` (20 rad/s^2: more than full aileron on the
   c172p (7.8 rad/s^2) plus any unmodelled moment a fault or gust gives a light aircraft;
   0.1 rad/s of gyro noise). The roll angle may differ from the last accepted one plus
   ``p dt`` by at most ``MAX_ATTITUDE_STEP_RAD + MAX_RATE_RPS * dt``, and the pitch likewise.
3. The vehicle's clock, judged before the values: a time stamp equal to the last is a repeat
   (not a rejection); a jump backwards, or forwards by more than ``JUMP_S``, is rejected unless
   the next sample confirms the new clock (then it is a restart or a clock jump:
   ``clock_event``). A sample whose values fail 1 or 2 still advances the clock.

VFR_HUD and AOA_SSA samples are checked against bounds (airspeed 0..700 m/s, |alpha|,
|beta| <= 45 deg) and change (airspeed by at most ``MAX_AIRSPEED_ACCEL`` m/s^2 times the
vehicle time since the last accepted sample, plus 2 m/s).

A rejected sample is not folded into the vehicle's state: the loop holds its last override
and does not step the law. ``consecutive`` counts rejections in a row (the loop disengages
at ``MAX_CONSECUTIVE``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MAX_RATE_RPS = 4.0
MAX_ACCEL_RPS2 = 20.0
RATE_NOISE_RPS = 0.1
MAX_ATTITUDE_STEP_RAD = 0.05
MAX_AIRSPEED_MPS = 700.0
MAX_AIRSPEED_ACCEL = 20.0
MAX_AERO_ANGLE_DEG = 45.0
JUMP_S = 1.0
MAX_CONSECUTIVE = 3


@dataclass
class Verdict:
    """``ok``: fold the sample in; ``reason``: why not; ``repeat``: the time stamp of the
    last one again; ``clock_ok``: its time stamp is a plausible advance of the vehicle's clock
    (even if its values were rejected); ``clock_event``: 'restart' or 'jump' when this sample
    confirmed a new vehicle clock."""

    ok: bool
    reason: str = ""
    repeat: bool = False
    clock_ok: bool = False
    clock_event: str = ""


class SampleGate:
    """Plausibility of each sample against bounds, the last accepted one and the model."""

    def __init__(self, A_p: np.ndarray, B_p: np.ndarray, trim_aileron: float,
                 trim_rudder: float) -> None:
        self.A_p, self.B_p = np.asarray(A_p, float), np.asarray(B_p, float)
        self.trim = np.array([trim_aileron, trim_rudder])
        self.last: tuple | None = None  # the last accepted (t_ms, roll, pitch, p, q, r)
        self.clock_ms: int | None = None  # the vehicle's clock as last accepted
        self._candidate: int | None = None  # a jumped time stamp awaiting confirmation
        self._last_air: tuple[int, float] | None = None  # (t_ms, airspeed)
        self.rejected = 0
        self.consecutive = 0
        self.last_reason = ""

    def attitude(self, m, beta: float, applied: tuple[float, float]) -> Verdict:
        """Check one ATTITUDE; ``beta`` the last sideslip, ``applied`` (aileron, rudder)."""
        t = int(m.time_boot_ms)
        event = ""
        if self.clock_ms is not None:
            dt_clock = t - self.clock_ms
            if dt_clock == 0:
                return Verdict(False, repeat=True)
            if not 0 < dt_clock <= JUMP_S * 1000:
                if self._candidate is None or not 0 < t - self._candidate <= JUMP_S * 1000:
                    self._candidate = t
                    return self._reject(f"ATTITUDE clock jump {self.clock_ms} -> {t} ms")
                event = "restart" if t < self.clock_ms else "jump"
                self.last = None
        self._candidate = None
        self.clock_ms = t  # the time stamp is plausible, whatever the values
        x = (m.roll, m.pitch, m.rollspeed, m.pitchspeed, m.yawspeed)
        if not (abs(x[0]) <= math.pi and abs(x[1]) <= math.pi / 2
                and all(abs(v) <= MAX_RATE_RPS for v in x[2:])):
            return self._reject(f"ATTITUDE out of bounds (roll {x[0]:.3g}, pitch {x[1]:.3g}, "
                                f"rates {x[2]:.3g}/{x[3]:.3g}/{x[4]:.3g})", clock_ok=True)
        if self.last is not None:
            reason = self._change(x, (t - self.last[0]) / 1000.0, beta, applied)
            if reason:
                return self._reject(reason, clock_ok=True)
        self.last = (t, *x)
        self.consecutive = 0
        return Verdict(True, clock_ok=True, clock_event=event)

    def _change(self, x: tuple, dt: float, beta: float,
                applied: tuple[float, float]) -> str:
        _, roll0, pitch0, p0, q0, r0 = self.last
        u = np.asarray(applied, float)
        u = np.where(np.isfinite(u), u, self.trim)  # not reported yet: take the trim
        xdot = self.A_p @ np.array([beta, p0, r0, roll0]) + self.B_p @ (u - self.trim)
        bound = MAX_ACCEL_RPS2 * dt + RATE_NOISE_RPS
        for name, got, predicted in (("p", x[2], p0 + dt * xdot[1]), ("q", x[3], q0),
                                     ("r", x[4], r0 + dt * xdot[2])):
            if abs(got - predicted) > bound:
                return (f"ATTITUDE {name} {got:.3g} rad/s, predicted {predicted:.3g} "
                        f"+- {bound:.2g}")
        step = MAX_ATTITUDE_STEP_RAD + MAX_RATE_RPS * dt
        roll_pred = roll0 + p0 * dt
        d_roll = (x[0] - roll_pred + math.pi) % (2 * math.pi) - math.pi
        if abs(d_roll) > step or abs(x[1] - pitch0) > step:
            return f"ATTITUDE roll/pitch step {x[0]:.3g}/{x[1]:.3g} rad beyond {step:.2g}"
        return ""

    def air_data(self, kind: str, m, t_ms: int) -> Verdict:
        """Check one VFR_HUD (airspeed) or AOA_SSA (alpha, beta in degrees)."""
        if kind == "AOA_SSA":
            if abs(m.AOA) > MAX_AERO_ANGLE_DEG or abs(m.SSA) > MAX_AERO_ANGLE_DEG:
                return self._reject(f"AOA_SSA out of bounds ({m.AOA:.3g}, {m.SSA:.3g} deg)")
            return Verdict(True)
        v = m.airspeed
        if not 0 <= v <= MAX_AIRSPEED_MPS:
            return self._reject(f"VFR_HUD airspeed {v:.3g} m/s out of bounds")
        if self._last_air is not None:
            dt = max(0.0, (t_ms - self._last_air[0]) / 1000.0)
            if abs(v - self._last_air[1]) > MAX_AIRSPEED_ACCEL * dt + 2.0:
                return self._reject(f"VFR_HUD airspeed step {self._last_air[1]:.3g} -> "
                                    f"{v:.3g} m/s")
        self._last_air = (t_ms, v)
        return Verdict(True)

    def _reject(self, reason: str, clock_ok: bool = False) -> Verdict:
        self.rejected += 1
        self.consecutive += 1
        self.last_reason = reason
        return Verdict(False, reason, clock_ok=clock_ok)
