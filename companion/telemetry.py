"""The vehicle's state as telemetry tells it, with a receipt time per source.

Sources and what they give (SI units, radians):
- ATTITUDE: roll, pitch, yaw and the body rates p, q, r;
- VFR_HUD: airspeed, groundspeed, altitude (MSL), climb rate, throttle;
- GLOBAL_POSITION_INT: altitude MSL and above home, vertical speed;
- AOA_SSA: angle of attack and sideslip (ArduPilot sends degrees);
- SERVO_OUTPUT_RAW: the PWM the autopilot drove each servo with, the *applied* input that the
  laws' filters need (Eq 2.12);
- HEARTBEAT: armed flag and custom mode; RC_CHANNELS: the pilot's switch channel.

A message carrying a non-finite number is kept out of the state and counted in
``rejected``, with the field named in ``last_rejection``, so a NaN never reaches a law.

Each source keeps two receipt times: ``received`` on the companion's monotonic clock and
``received_vehicle_ms`` on the vehicle's (the ATTITUDE time stamp in force when it came), so
that a stream is fresh by itself on the vehicle's clock whatever the others do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from operator import attrgetter

SOURCES = ("ATTITUDE", "VFR_HUD", "GLOBAL_POSITION_INT", "AOA_SSA", "SERVO_OUTPUT_RAW",
           "HEARTBEAT", "RC_CHANNELS")

_FIELDS = {
    "ATTITUDE": ("roll", "pitch", "yaw", "rollspeed", "pitchspeed", "yawspeed"),
    "VFR_HUD": ("airspeed", "groundspeed", "alt", "climb", "throttle"),
    "GLOBAL_POSITION_INT": ("alt", "relative_alt", "vz"),
    "AOA_SSA": ("AOA", "SSA"),
}
_VALUES = {kind: attrgetter(*names) for kind, names in _FIELDS.items()}
MAV_MODE_FLAG_SAFETY_ARMED = 128
_SERVO_FIELDS = tuple(f"servo{i}_raw" for i in range(1, 17))
_RC_FIELDS = tuple(f"chan{i}_raw" for i in range(1, 19))


def _pwm(m, names: tuple[str, ...]) -> list[int]:
    """The PWM fields ``names`` of ``m``, 0 for one absent or None (a MAVLink 1 message has no
    extension fields)."""
    try:
        values = attrgetter(*names)(m)
    except AttributeError:
        values = (getattr(m, name, 0) for name in names)
    return [v or 0 for v in values]


def servo_pwm(m) -> list[int]:
    """A SERVO_OUTPUT_RAW's 16 servo PWMs (0: not reported)."""
    return _pwm(m, _SERVO_FIELDS)


@dataclass
class VehicleState:
    """Latest telemetry; ``received[source]`` is the monotonic time it last arrived."""

    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    p: float = 0.0
    q: float = 0.0
    r: float = 0.0
    airspeed: float = 0.0
    groundspeed: float = 0.0
    alt_msl: float = 0.0
    alt_rel: float = 0.0
    climb: float = 0.0
    throttle_pct: float = 0.0
    alpha: float = 0.0
    beta: float = 0.0
    servo_pwm: list[int] = field(default_factory=lambda: [0] * 16)
    rc_pwm: list[int] = field(default_factory=lambda: [0] * 18)
    armed: bool = False
    custom_mode: int = -1
    vehicle_time_ms: int = 0
    received: dict[str, float] = field(default_factory=dict)
    received_vehicle_ms: dict[str, int] = field(default_factory=dict)
    rejected: int = 0
    last_rejection: str = ""

    def update(self, msg, t_rx: float) -> str | None:
        """Fold one message in; returns its source name if it is one we use, else None."""
        kind = msg.get_type()
        fold = _FOLD.get(kind)
        if fold is None:
            return None
        if kind == "ATTITUDE":
            self.vehicle_time_ms = msg.time_boot_ms  # the clock stays valid with a bad field
        values = _VALUES.get(kind)
        # one sum on the hot path (finite only if every term is); each value only if not
        if values is not None and not math.isfinite(sum(values(msg))):
            for name in _FIELDS[kind]:
                value = getattr(msg, name)
                if not math.isfinite(value):
                    self.rejected += 1
                    self.last_rejection = f"{kind}.{name} = {value}"
                    return None
        fold(self, msg)
        self.received[kind] = t_rx
        self.received_vehicle_ms[kind] = self.vehicle_time_ms
        return kind

    def age(self, source: str, now: float) -> float:
        """Seconds since ``source`` last arrived (inf if never)."""
        return now - self.received.get(source, -math.inf)

    def vehicle_age(self, source: str) -> float:
        """Vehicle seconds since ``source`` last arrived (inf if never)."""
        if source not in self.received_vehicle_ms:
            return math.inf
        return (self.vehicle_time_ms - self.received_vehicle_ms[source]) / 1000.0

    def _attitude(self, m) -> None:
        self.roll, self.pitch, self.yaw = m.roll, m.pitch, m.yaw
        self.p, self.q, self.r = m.rollspeed, m.pitchspeed, m.yawspeed

    def _vfr_hud(self, m) -> None:
        self.airspeed, self.groundspeed = m.airspeed, m.groundspeed
        self.climb, self.throttle_pct = m.climb, float(m.throttle)
        self.alt_msl = m.alt

    def _global_position_int(self, m) -> None:
        self.alt_msl = m.alt / 1000.0
        self.alt_rel = m.relative_alt / 1000.0
        self.climb = -m.vz / 100.0

    def _aoa_ssa(self, m) -> None:
        self.alpha, self.beta = math.radians(m.AOA), math.radians(m.SSA)

    def _servo_output_raw(self, m) -> None:
        self.servo_pwm = servo_pwm(m)

    def _rc_channels(self, m) -> None:
        self.rc_pwm = _pwm(m, _RC_FIELDS)

    def _heartbeat(self, m) -> None:
        self.armed = bool(m.base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
        self.custom_mode = m.custom_mode


_FOLD = {kind: getattr(VehicleState, "_" + kind.lower()) for kind in SOURCES}
"""Each source's fold into the state."""
