"""The gate between telemetry and the laws: one implausible sample never reaches a law.

The rule, per ATTITUDE sample (the frame's clock and the lateral state):

1. Physical bounds: |roll| <= pi, |pitch| <= pi/2, |p|, |q|, |r| <= ``MAX_RATE_RPS``
   (4 rad/s, 230 deg/s: beyond what a fixed-wing aircraft of this class rotates at).
2. Change against the last accepted sample, ``dt`` apart on the vehicle's clock, measured
   against the design's prediction: p and r are predicted by the lateral model
   ``x_dot = A_p x + B_p (u - u_trim)`` (x = beta, p, r, phi; u the applied aileron and
   rudder), q by the pitch row of the longitudinal model (``PitchModel``: w from airspeed and
   alpha, q; the applied throttle and elevator), or by holding it without one. The surfaces
   in force over the interval are not known exactly (an actuator and link delay the companion
   is not told): the prediction is the range the model gives for every input reported over
   the last ``INPUT_SPAN_S`` (each input between its lowest and highest value there). A rate
   may lie outside that range by at most ``MAX_ACCEL_RPS2 * dt + RATE_NOISE_RPS`` (20
   rad/s^2 of unmodelled acceleration, a fault's or a gust's; 0.1 rad/s of gyro noise). The
   roll angle may differ from the last accepted one plus ``p dt`` by at most
   ``MAX_ATTITUDE_STEP_RAD + MAX_RATE_RPS * dt``, and the pitch likewise. (Holding q was
   wrong for a real full-elevator reversal: about 25 rad/s^2 on the c172p, 10.5 rad/s^2 per
   unit of elevator, rejected as implausible in the pitch limit cycle of an untold 30 ms
   actuator delay.)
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
from collections import deque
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
INPUT_SPAN_S = 0.1
"""How far back a reported input may still be the one in force (servo and link delays)."""


@dataclass(frozen=True)
class PitchModel:
    """The pitch-rate row of the longitudinal model about its trim: ``q_dot = a_u (V cos alpha
    - V_0 cos alpha_0) + a_w (V sin alpha - V_0 sin alpha_0) + a_q q + b_th (throttle -
    throttle_0) + b_e (elevator - elevator_0)`` (V the reported airspeed, V_0 its trim)."""

    a_u: float
    a_w: float
    a_q: float
    b_th: float
    b_e: float
    airspeed_mps: float
    alpha_rad: float
    throttle: float
    elevator: float

    @classmethod
    def from_design(cls, model, airspeed_mps: float) -> PitchModel:
        """From an ``AirframeModel`` (states u, w, theta, q[, h]; inputs throttle, elevator)
        and the trim airspeed as the vehicle reports it."""
        i = {name: k for k, name in enumerate(model.state_order)}
        row, b = np.asarray(model.A)[i["q"]], np.asarray(model.B)[i["q"]]
        return cls(float(row[i["u"]]), float(row[i["w"]]), float(row[i["q"]]), float(b[0]),
                   float(b[1]), airspeed_mps, model.alpha_rad, model.throttle_trim,
                   model.elevator_trim)

    def q_dot(self, q: float, airspeed: float, alpha: float, throttle: float,
              elevator: float) -> float:
        du = airspeed * math.cos(alpha) - self.airspeed_mps * math.cos(self.alpha_rad)
        dw = airspeed * math.sin(alpha) - self.airspeed_mps * math.sin(self.alpha_rad)
        return (self.a_u * du + self.a_w * dw + self.a_q * q
                + self.b_th * (throttle - self.throttle) + self.b_e * (elevator - self.elevator))


@dataclass(frozen=True)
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


_REPEAT = Verdict(False, repeat=True)
_PLAUSIBLE = Verdict(True, clock_ok=True)
_AIR_OK = Verdict(True)
"""The verdicts of most samples, made once."""


class SampleGate:
    """Plausibility of each sample against bounds, the last accepted one and the model."""

    def __init__(self, A_p: np.ndarray, B_p: np.ndarray, trim_aileron: float,
                 trim_rudder: float, pitch: PitchModel | None = None) -> None:
        self.A_p, self.B_p = np.asarray(A_p, float), np.asarray(B_p, float)
        self.trim = np.array([trim_aileron, trim_rudder])
        self.pitch = pitch
        # the model's rows as floats (a frame's check is a few scalars: no arrays per frame)
        self._rows = {name: (tuple(map(float, self.A_p[i])), tuple(map(float, self.B_p[i])),
                             float(self.B_p[i] @ self.trim)) for name, i in (("p", 1), ("r", 2))}
        self._trim_inputs = (trim_aileron, trim_rudder,
                             *((pitch.throttle, pitch.elevator) if pitch else (0.0, 0.0)))
        self._inputs: deque[tuple[int, tuple[float, ...]]] = deque()  # (t_ms, reported inputs)
        self.last: tuple | None = None  # the last accepted (t_ms, roll, pitch, p, q, r)
        self.clock_ms: int | None = None  # the vehicle's clock as last accepted
        self._candidate: int | None = None  # a jumped time stamp awaiting confirmation
        self._last_air: tuple[int, float] | None = None  # (t_ms, airspeed)
        self.rejected = 0
        self.consecutive = 0
        self.last_reason = ""

    def attitude(self, m, beta: float, applied: tuple[float, ...],
                 air: tuple[float, float] | None = None) -> Verdict:
        """Check one ATTITUDE; ``beta`` the last sideslip, ``applied`` the reported (aileron,
        rudder[, throttle, elevator]), ``air`` the last (airspeed, alpha): with both and a
        ``PitchModel`` q is predicted, else held."""
        t = int(m.time_boot_ms)
        event = ""
        if self.clock_ms is not None:
            dt_clock = t - self.clock_ms
            if dt_clock == 0:
                return _REPEAT
            if not 0 < dt_clock <= JUMP_S * 1000:
                if self._candidate is None or not 0 < t - self._candidate <= JUMP_S * 1000:
                    self._candidate = t
                    return self._reject(f"ATTITUDE clock jump {self.clock_ms} -> {t} ms")
                event = "restart" if t < self.clock_ms else "jump"
                self.last = None
                self._inputs.clear()
        self._candidate = None
        self.clock_ms = t  # the time stamp is plausible, whatever the values
        x = (m.roll, m.pitch, m.rollspeed, m.pitchspeed, m.yawspeed)
        if not (abs(x[0]) <= math.pi and abs(x[1]) <= math.pi / 2
                and all(abs(v) <= MAX_RATE_RPS for v in x[2:])):
            return self._reject(f"ATTITUDE out of bounds (roll {x[0]:.3g}, pitch {x[1]:.3g}, "
                                f"rates {x[2]:.3g}/{x[3]:.3g}/{x[4]:.3g})", clock_ok=True)
        self._remember(t, applied)
        if self.last is not None:
            reason = self._change(x, (t - self.last[0]) / 1000.0, beta, air)
            if reason:
                return self._reject(reason, clock_ok=True)
        self.last = (t, *x)
        self.consecutive = 0
        return Verdict(True, clock_ok=True, clock_event=event) if event else _PLAUSIBLE

    def _remember(self, t_ms: int, applied: tuple[float, ...]) -> None:
        """Keep the inputs reported over the last ``INPUT_SPAN_S`` (not reported yet: trim)."""
        trim = self._trim_inputs
        u = tuple(v if math.isfinite(v) else trim[k] for k, v in enumerate(applied))
        if self._inputs and len(self._inputs[0][1]) != len(u):
            self._inputs.clear()
        self._inputs.append((t_ms, u))
        while self._inputs[0][0] < t_ms - INPUT_SPAN_S * 1000:
            self._inputs.popleft()

    def _change(self, x: tuple, dt: float, beta: float,
                air: tuple[float, float] | None) -> str:
        _, roll0, pitch0, p0, q0, r0 = self.last
        columns = tuple(zip(*(u for _, u in self._inputs), strict=True))
        lo, hi = tuple(map(min, columns)), tuple(map(max, columns))
        bound = MAX_ACCEL_RPS2 * dt + RATE_NOISE_RPS
        (a0, a1, a2, a3), b, trimmed = self._rows["p"]
        base = 0 + a0 * beta + a1 * p0 + a2 * r0 + a3 * roll0 - trimmed
        reason = _beyond("p", x[2], *_window(p0, dt, base, b, lo, hi), bound)
        if reason:
            return reason
        if self.pitch is not None and air is not None and len(lo) == 4:
            pm = self.pitch
            base = pm.q_dot(q0, air[0], air[1], pm.throttle, pm.elevator) \
                - pm.b_th * pm.throttle - pm.b_e * pm.elevator
            window = _window(q0, dt, base, (pm.b_th, pm.b_e), lo[2:], hi[2:])
        else:
            window = (q0, q0)  # no model: q held
        reason = _beyond("q", x[3], *window, bound)
        if reason:
            return reason
        (a0, a1, a2, a3), b, trimmed = self._rows["r"]
        base = 0 + a0 * beta + a1 * p0 + a2 * r0 + a3 * roll0 - trimmed
        reason = _beyond("r", x[4], *_window(r0, dt, base, b, lo, hi), bound)
        if reason:
            return reason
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
            return _AIR_OK
        v = m.airspeed
        if not 0 <= v <= MAX_AIRSPEED_MPS:
            return self._reject(f"VFR_HUD airspeed {v:.3g} m/s out of bounds")
        if self._last_air is not None:
            dt = max(0.0, (t_ms - self._last_air[0]) / 1000.0)
            if abs(v - self._last_air[1]) > MAX_AIRSPEED_ACCEL * dt + 2.0:
                return self._reject(f"VFR_HUD airspeed step {self._last_air[1]:.3g} -> "
                                    f"{v:.3g} m/s")
        self._last_air = (t_ms, v)
        return _AIR_OK

    def _reject(self, reason: str, clock_ok: bool = False) -> Verdict:
        self.rejected += 1
        self.consecutive += 1
        self.last_reason = reason
        return Verdict(False, reason, clock_ok=clock_ok)


def _window(held: float, dt: float, base: float, b: tuple[float, float],
            lo: tuple[float, ...], hi: tuple[float, ...]) -> tuple[float, float]:
    """The range of a rate the model predicts from ``held`` over ``dt``: ``base`` plus each
    input's ``b`` times its lowest to highest value (``lo``, ``hi``)."""
    e0, e1 = (b[0] * lo[0], b[0] * hi[0]), (b[1] * lo[1], b[1] * hi[1])
    return (held + dt * (base + (0 + min(e0) + min(e1))),
            held + dt * (base + (0 + max(e0) + max(e1))))


def _beyond(name: str, got: float, low: float, high: float, bound: float) -> str:
    """Why the rate ``got`` lies more than ``bound`` outside [low, high], or ""."""
    if low - bound <= got <= high + bound:
        return ""
    return (f"ATTITUDE {name} {got:.3g} rad/s, predicted {(low + high) / 2:.3g} "
            f"+- {(high - low) / 2 + bound:.2g}")
