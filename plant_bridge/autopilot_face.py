"""The ArduPlane-like MAVLink face of the fake vehicle (the only pymavlink module of plant_bridge).

What a companion can see and do, and how it follows ArduPlane (sources: ArduPilot
``libraries/GCS_MAVLink/GCS_Common.cpp``, ``GCS.cpp``, ``ArduPlane/GCS_Plane.cpp``,
``ArduPlane/GCS_Mavlink.cpp``, ``ArduPlane/mode_fbwa.cpp``, ``libraries/RC_Channel``):

- HEARTBEAT 1 Hz: MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_ARDUPILOTMEGA, custom_mode = ArduPlane mode
  number, base_mode = CUSTOM_MODE_ENABLED | MANUAL_INPUT_ENABLED (stick mixing) | STABILIZE_ENABLED
  (every mode but MANUAL) | SAFETY_ARMED; system_status STANDBY disarmed, ACTIVE armed (flying).
- Modes: MANUAL (0) and FBWA (5) are flown; every other mode number is refused with
  MAV_RESULT_FAILED, as ArduPilot's ``_set_mode_common`` answers a failed ``set_mode``; a base_mode
  without CUSTOM_MODE_ENABLED gets UNSUPPORTED. SET_MODE is acked with command = 11 (the message
  id), as ArduPilot does.
- SYS_STATUS bits as ``GCS::update_sensor_status_flags`` + ``GCS_Plane``: gyro, accel, mag, baro,
  GPS, airspeed, AHRS, battery (present), motor outputs, pre-arm, RC receiver (healthy while RC
  input, i.e. an override, arrived in the last 200 ms), rate control and attitude stabilization
  enabled in every mode but MANUAL.
- Streams in ArduPlane's SR groups (SRn_RAW_SENS: SCALED_IMU, RAW_IMU; SRn_EXT_STAT: SYS_STATUS,
  GPS_RAW_INT; SRn_POSITION: GLOBAL_POSITION_INT; SRn_RC_CHAN: SERVO_OUTPUT_RAW, RC_CHANNELS;
  SRn_EXTRA1: ATTITUDE, AOA_SSA, SIMSTATE (true attitude and rates, as SITL); SRn_EXTRA2:
  VFR_HUD), ArduPlane defaults 1 Hz each (PARAMS 10, ADSB 5); REQUEST_DATA_STREAM sets a
  group's SR parameter of that link, MAV_CMD_SET_MESSAGE_INTERVAL one message (0 = default,
  -1 = off). HOME_POSITION and AUTOPILOT_VERSION on MAV_CMD_REQUEST_MESSAGE (or by interval).
  Rates are in sim time and capped at the frame rate.
- Parameters: every parameter is a MAV_PARAM_TYPE_REAL32 float. PARAM_SET replies go to all links
  with param_index = -1 (65535), as ``GCS::send_parameter_value``. Unlike ArduPilot (which only
  refuses NaN/inf), values outside the documented range are refused too; a refused set is answered
  with the unchanged value.
- RC_CHANNELS_OVERRIDE (``GCS_MAVLINK::handle_rc_channels_override``, ``RC_Channel::has_override``):
  only from sysid == SYSID_MYGCS; channels 1-8: 0 releases, 65535 leaves unchanged, any other
  value overrides; 9-18: 0 and 65535 ignored, 65534 releases. Each channel's override lapses
  RC_OVERRIDE_TIME seconds (sim time) after it was last set; RC_OVERRIDE_TIME = 0 disables
  overrides, < 0 never expires.
- COMMAND_LONG / COMMAND_INT: ARM_DISARM (arm when armed: ACCEPTED; disarm while flying without
  force 21196: FAILED, as AP_Arming_Plane; param1 not 0/1: UNSUPPORTED), DO_SET_MODE,
  SET_MESSAGE_INTERVAL (unknown message: DENIED), REQUEST_MESSAGE (unknown: FAILED),
  REQUEST_AUTOPILOT_CAPABILITIES; anything else UNSUPPORTED.
- MAVLink2 signing (optional): outgoing frames signed; unsigned frames rejected except
  RADIO_STATUS (ArduPilot's accept list), wrong-key and replayed (timestamp not increasing per
  link/sysid/compid, or a new stream more than 60 s old) frames rejected; each counted.
- Robustness: every datagram is parsed on its own (a truncated frame never swallows the next
  datagram); garbage, bad CRCs, unknown ids and parser exceptions are counted, never raised;
  input handling per frame has a wall-time budget so floods never stall the frame loop.

PWM conventions (ArduPilot, RCn_REVERSED = 0): RC1 (roll) above trim = roll right, RC2 (pitch)
above trim = nose up (FBWA: ``nav_pitch_cd = norm_input * LIM_PITCH_MAX``), RC3 throttle
min..max = 0..1, RC4 (yaw) above trim = nose right. ``norm = (pwm - trim)/(max - trim)`` above
trim, ``(pwm - trim)/(trim - min)`` below, times -1 if reversed, clipped to [-1, 1]; throttle
``(pwm - min)/(max - min)``. These match the ``Controls`` signs one to one. SERVO_OUTPUT_RAW maps
the applied ``Controls`` back through SERVO1..4 (aileron, elevator, throttle, rudder) the same way.
"""

from __future__ import annotations

import hashlib
import math
import os
import select
import socket
import struct
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

mavutil.set_dialect("ardupilotmega")
mavlink = mavutil.mavlink

from plant_bridge.aircraft import AircraftPlant, AircraftState, Controls  # noqa: E402
from plant_bridge.stabilizer import Demands, Stabilizer  # noqa: E402

# ArduPlane Mode::Number (ArduPlane/mode.h)
PLANE_MODES = {
    0: "MANUAL", 1: "CIRCLE", 2: "STABILIZE", 3: "TRAINING", 4: "ACRO", 5: "FBWA", 6: "FBWB",
    7: "CRUISE", 8: "AUTOTUNE", 10: "AUTO", 11: "RTL", 12: "LOITER", 13: "TAKEOFF",
    14: "AVOID_ADSB", 15: "GUIDED", 16: "INITIALISING", 17: "QSTABILIZE", 18: "QHOVER",
    19: "QLOITER", 20: "QLAND", 21: "QRTL", 22: "QAUTOTUNE", 23: "QACRO", 24: "THERMAL",
    25: "LOITER_ALT_QLAND",
}
MODE_MANUAL = 0
MODE_FBWA = 5
FLOWN_MODES = (MODE_MANUAL, MODE_FBWA)

FORCE_ARM_MAGIC = 21196
UINT16_MAX = 65535

# SR stream groups (ArduPlane/GCS_Mavlink.cpp STREAM_*_msgs), only the messages this face makes.
STREAM_GROUPS: dict[str, tuple[int, tuple[int, ...]]] = {
    "RAW_SENS": (mavlink.MAV_DATA_STREAM_RAW_SENSORS,
                 (mavlink.MAVLINK_MSG_ID_RAW_IMU, mavlink.MAVLINK_MSG_ID_SCALED_IMU)),
    "EXT_STAT": (mavlink.MAV_DATA_STREAM_EXTENDED_STATUS,
                 (mavlink.MAVLINK_MSG_ID_SYS_STATUS, mavlink.MAVLINK_MSG_ID_GPS_RAW_INT)),
    "RC_CHAN": (mavlink.MAV_DATA_STREAM_RC_CHANNELS,
                (mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, mavlink.MAVLINK_MSG_ID_RC_CHANNELS)),
    "RAW_CTRL": (mavlink.MAV_DATA_STREAM_RAW_CONTROLLER, ()),
    "POSITION": (mavlink.MAV_DATA_STREAM_POSITION, (mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,)),
    "EXTRA1": (mavlink.MAV_DATA_STREAM_EXTRA1,
               (mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_AOA_SSA,
                mavlink.MAVLINK_MSG_ID_SIMSTATE)),
    "EXTRA2": (mavlink.MAV_DATA_STREAM_EXTRA2, (mavlink.MAVLINK_MSG_ID_VFR_HUD,)),
    "EXTRA3": (mavlink.MAV_DATA_STREAM_EXTRA3, ()),
    "PARAMS": (mavlink.MAV_DATA_STREAM_ALL + 100, ()),
    "ADSB": (mavlink.MAV_DATA_STREAM_ALL + 101, ()),
}
SR_DEFAULTS = {"RAW_SENS": 1, "EXT_STAT": 1, "RC_CHAN": 1, "RAW_CTRL": 1, "POSITION": 1,
               "EXTRA1": 1, "EXTRA2": 1, "EXTRA3": 1, "PARAMS": 10, "ADSB": 5}
ON_REQUEST_ONLY = (mavlink.MAVLINK_MSG_ID_HOME_POSITION, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
SENDABLE = tuple(m for _, (_, ms) in STREAM_GROUPS.items() for m in ms) + ON_REQUEST_ONLY + (
    mavlink.MAVLINK_MSG_ID_HEARTBEAT,
)
UNSIGNED_ACCEPT = (mavlink.MAVLINK_MSG_ID_RADIO_STATUS, mavlink.MAVLINK_MSG_ID_RADIO)

S = mavlink  # short alias for the sensor-bit constants below
SENSOR_ALWAYS = (
    S.MAV_SYS_STATUS_SENSOR_3D_GYRO | S.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | S.MAV_SYS_STATUS_SENSOR_3D_MAG | S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | S.MAV_SYS_STATUS_SENSOR_GPS | S.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
    | S.MAV_SYS_STATUS_AHRS | S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | S.MAV_SYS_STATUS_PREARM_CHECK
)
SENSOR_CONTROLLERS = (
    S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | S.MAV_SYS_STATUS_SENSOR_YAW_POSITION | S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
)


# --------------------------------------------------------------------------- parameters
@dataclass
class Param:
    """One parameter: a float with its allowed range and an optional setter hook."""

    value: float
    minimum: float
    maximum: float
    doc: str = ""
    on_set: Callable[[float], None] | None = None


class ParamTable:
    """Ordered float parameters (ArduPilot-style names, at most 16 characters)."""

    def __init__(self) -> None:
        self._p: dict[str, Param] = {}
        self._names: list[str] = []

    def add(self, name: str, value: float, minimum: float, maximum: float, doc: str = "",
            on_set: Callable[[float], None] | None = None) -> None:
        if len(name) > 16:
            raise ValueError(f"parameter name {name!r} is longer than 16 characters")
        if name not in self._p:
            self._names.append(name)
        self._p[name] = Param(float(value), float(minimum), float(maximum), doc, on_set)

    def __contains__(self, name: str) -> bool:
        return name in self._p

    def __getitem__(self, name: str) -> float:
        return self._p[name].value

    def __len__(self) -> int:
        return len(self._names)

    def names(self) -> list[str]:
        return list(self._names)

    def spec(self, name: str) -> Param:
        return self._p[name]

    def index(self, name: str) -> int:
        return self._names.index(name)

    def name_at(self, index: int) -> str | None:
        return self._names[index] if 0 <= index < len(self._names) else None

    def set(self, name: str, value: float) -> bool:
        """Set ``name`` to ``value``; False (unchanged) if unknown, non-finite or out of range."""
        p = self._p.get(name)
        if p is None or not math.isfinite(value) or not (p.minimum <= value <= p.maximum):
            return False
        value = float(struct.unpack("<f", struct.pack("<f", value))[0])  # REAL32 on the wire
        if p.on_set is not None:
            try:
                p.on_set(value)
            except ValueError:
                return False
        p.value = value
        return True


# --------------------------------------------------------------------------- RC and PWM
@dataclass
class RcRange:
    """RCn_MIN/TRIM/MAX/REVERSED (or SERVOn_*) of one channel."""

    minimum: float = 1100.0
    trim: float = 1500.0
    maximum: float = 1900.0
    reversed: bool = False


def pwm_to_angle(pwm: float, r: RcRange) -> float:
    """ArduPilot ``RC_Channel::norm_input`` for an angle channel: [-1, 1], reversal applied."""
    sign = -1.0 if r.reversed else 1.0
    if pwm < r.trim:
        span = r.trim - r.minimum
        v = 0.0 if span <= 0 else sign * (pwm - r.trim) / span
    else:
        span = r.maximum - r.trim
        v = 0.0 if span <= 0 else sign * (pwm - r.trim) / span
    return max(-1.0, min(1.0, v))


def pwm_to_range(pwm: float, r: RcRange) -> float:
    """A range channel (throttle): ``(pwm - min) / (max - min)`` in [0, 1], reversal applied."""
    span = r.maximum - r.minimum
    if span <= 0:
        return 0.0
    v = (pwm - r.minimum) / span
    if r.reversed:
        v = 1.0 - v
    return max(0.0, min(1.0, v))


def angle_to_pwm(v: float, r: RcRange) -> int:
    """Inverse of ``pwm_to_angle`` (SRV_Channel output scaling)."""
    v = max(-1.0, min(1.0, -v if r.reversed else v))
    pwm = r.trim + v * ((r.maximum - r.trim) if v >= 0 else (r.trim - r.minimum))
    return int(round(pwm))


def range_to_pwm(v: float, r: RcRange) -> int:
    """Inverse of ``pwm_to_range``."""
    v = max(0.0, min(1.0, v))
    if r.reversed:
        v = 1.0 - v
    return int(round(r.minimum + v * (r.maximum - r.minimum)))


class RcOverrides:
    """RC_CHANNELS_OVERRIDE state with ArduPilot semantics, timed in sim seconds."""

    def __init__(self, n: int = 18) -> None:
        self.value = [0] * n
        self.time_s = [-math.inf] * n

    def apply(self, raw: list[int], t_s: float) -> None:
        """Apply one message's chan1..18 values received at sim time ``t_s``."""
        for i, v in enumerate(raw[: len(self.value)]):
            if i < 8:
                if v == UINT16_MAX:
                    continue
                self.value[i] = v  # 0 releases
            else:
                if v in (0, UINT16_MAX):
                    continue
                self.value[i] = 0 if v == UINT16_MAX - 1 else v
            self.time_s[i] = t_s

    def active(self, ch: int, t_s: float, timeout_s: float) -> int | None:
        """PWM override of channel ``ch`` (1-based) in force at ``t_s``, or None."""
        i = ch - 1
        if not 0 <= i < len(self.value) or self.value[i] == 0:
            return None
        if timeout_s == 0:
            return None
        if timeout_s < 0 or t_s - self.time_s[i] < timeout_s:
            return self.value[i]
        return None

    def clear(self) -> None:
        self.value = [0] * len(self.value)


# --------------------------------------------------------------------------- signing
def load_signing_key(path: str | os.PathLike[str]) -> bytes:
    """A 32-byte MAVLink2 signing key from a file.

    The file holds 32 raw bytes, or 64 hex digits, or a passphrase whose SHA-256 is the key
    (as MAVProxy's ``signing setup PASSPHRASE``). ValueError names what is wrong.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise ValueError(f"signing key file {str(p)!r}: {e.strerror}") from None
    if len(data) == 32:
        return data
    text = data.decode("utf-8", "replace").strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text)
        except ValueError:
            pass
    if not text:
        raise ValueError(f"signing key file {str(p)!r} is empty")
    return hashlib.sha256(text.encode("utf-8")).digest()


# --------------------------------------------------------------------------- links
@dataclass
class Counters:
    """What came in, and what was refused (exposed for tests and the truth log)."""

    datagrams: int = 0
    messages: int = 0
    bad_prefix: int = 0
    bad_crc: int = 0
    bad_length: int = 0
    truncated: int = 0
    unknown_msgid: int = 0
    other_bad: int = 0
    parser_exceptions: int = 0
    unsigned_rejected: int = 0
    bad_signature: int = 0
    replayed: int = 0
    overrides_accepted: int = 0
    overrides_wrong_sysid: int = 0
    not_for_us: int = 0
    budget_exhausted: int = 0
    tx_errors: int = 0
    ignored: int = 0
    """Datagrams of well-framed messages the vehicle does not act on (``HANDLED_IDS``)."""

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


VALID_PREFIXES = ("udpout:", "udpin:", "udp:", "tcp:", "tcpin:")


def check_endpoint(spec: str) -> None:
    """ValueError unless ``spec`` is ``udpout:|udpin:|udp:|tcp:|tcpin:HOST:PORT``."""
    if not spec.startswith(VALID_PREFIXES):
        raise ValueError(f"connection {spec!r} must start with one of {', '.join(VALID_PREFIXES)}")
    rest = spec.split(":", 1)[1]
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"connection {spec!r} must be PREFIX:HOST:PORT with 0 < PORT < 65536")


@dataclass
class Link:
    """One endpoint: a pymavlink connection used for its sockets and its MAVLink codec."""

    spec: str
    index: int
    conn: object
    kind: str
    clients: set = field(default_factory=set)
    intervals_us: dict[int, int] = field(default_factory=dict)
    next_due_us: dict[int, int] = field(default_factory=dict)
    param_queue: list[int] = field(default_factory=list)
    alive: bool = True

    @property
    def mav(self):  # noqa: ANN201 - pymavlink MAVLink codec
        return self.conn.mav

    def sockets(self) -> list[socket.socket]:
        c = self.conn
        if self.kind == "tcpin":
            return [c.port] if c.port is not None else [c.listen]
        return [c.port] if getattr(c, "port", None) is not None else []


def open_link(spec: str | mavutil.mavfile, index: int, sysid: int) -> Link:
    """Open one endpoint; ValueError with a one-line reason on failure.

    ``spec`` may also be an open pymavlink connection whose ``datagrams`` attribute is true
    (an end of the in-memory pipe of ``mission.pipe``): it is used as it is, kind ``pipe``,
    each write and each read one datagram, as on UDP.
    """
    if not isinstance(spec, str):
        if not getattr(spec, "datagrams", False):
            raise ValueError(f"endpoint {spec!r} is neither a connection string nor a "
                             "datagram connection")
        spec.mav.srcSystem = sysid
        spec.mav.srcComponent = mavlink.MAV_COMP_ID_AUTOPILOT1
        spec.mav.robust_parsing = True
        return Link(spec=spec.address, index=index, conn=spec, kind="pipe")
    check_endpoint(spec)
    kind = spec.split(":", 1)[0]
    if kind == "udp":
        kind = "udpin"
    try:
        conn = mavutil.mavlink_connection(
            spec, source_system=sysid, source_component=mavlink.MAV_COMP_ID_AUTOPILOT1,
            dialect="ardupilotmega", retries=0, reconnect_delay=0.1, input=True,
        )
    except (OSError, ValueError) as e:
        raise ValueError(f"cannot open {spec!r}: {e}") from None
    conn.mav.robust_parsing = True
    return Link(spec=spec, index=index, conn=conn, kind=kind)


# --------------------------------------------------------------------------- the face
class AutopilotFace:
    """ArduPlane-like MAVLink autopilot around an ``AircraftPlant``.

    The bridge calls, per frame: ``poll`` (via the clock) to take input, ``controls`` to get the
    commands for the next frame, then ``publish`` after the plant advanced.
    """

    def __init__(
        self,
        plant: AircraftPlant,
        endpoints: Iterable[str],
        *,
        rate_hz: float = 50.0,
        signing_key: bytes | None = None,
        sysid: int = 1,
        start_armed: bool = False,
        start_mode: int = MODE_MANUAL,
        input_budget_s: float | None = None,
    ) -> None:
        self.plant = plant
        self.rate_hz = float(rate_hz)
        self.frame_us = int(round(1e6 / self.rate_hz))
        self.input_budget_s = (0.4 / self.rate_hz) if input_budget_s is None else input_budget_s
        self.counters = Counters()
        self.sysid = sysid
        self.armed = bool(start_armed)
        if start_mode not in FLOWN_MODES:
            raise ValueError(f"start mode must be MANUAL (0) or FBWA (5), got {start_mode}")
        self.mode = start_mode
        self.t_s = 0.0
        self.answers_since_publish = 0
        self.last_rc_s = -math.inf
        self.overrides = RcOverrides()
        self.applied = plant.trim
        self._statustexts: list[tuple[int, str]] = []
        self._signing_key = signing_key
        self._sig_failed = False
        self._last_state: AircraftState | None = None
        self._truth_second = -1
        self._truth_faults: dict[str, float] = {}

        s0 = plant.state()
        self.home = (s0.lat_deg, s0.lon_deg, s0.alt_msl_m - s0.alt_agl_m)
        self.stabilizer = Stabilizer(plant.trim, s0.airspeed_mps, s0.pitch_rad)
        self.params = ParamTable()
        self._build_params(s0)

        self.links: list[Link] = []
        try:
            for i, spec in enumerate(endpoints):
                link = open_link(spec, i, sysid)
                self.links.append(link)
                self._init_link(link)
        except ValueError:
            self.close()
            raise
        if not self.links:
            raise ValueError("at least one --out endpoint is needed")

    # ----------------------------------------------------------------- parameters
    def _build_params(self, s0: AircraftState) -> None:
        p = self.params
        p.add("SYSID_THISMAV", self.sysid, 1, 255, "MAVLink system id of the vehicle",
              on_set=self._set_sysid)
        p.add("SYSID_MYGCS", 255, 1, 255, "only this sysid may send RC_CHANNELS_OVERRIDE")
        p.add("RC_OVERRIDE_TIME", 3.0, -1.0, 120.0, "s an override lasts; 0 off, <0 forever")
        p.add("RCMAP_ROLL", 1, 1, 8, "RC channel of roll")
        p.add("RCMAP_PITCH", 2, 1, 8, "RC channel of pitch")
        p.add("RCMAP_THROTTLE", 3, 1, 8, "RC channel of throttle")
        p.add("RCMAP_YAW", 4, 1, 8, "RC channel of yaw")
        for n in range(1, 9):
            trim = 1100 if n == 3 else 1500
            p.add(f"RC{n}_MIN", 1100, 800, 2200, "PWM us")
            p.add(f"RC{n}_TRIM", trim, 800, 2200, "PWM us")
            p.add(f"RC{n}_MAX", 1900, 800, 2200, "PWM us")
            p.add(f"RC{n}_REVERSED", 0, 0, 1, "0 normal, 1 reversed")
        # outputs 5-8 exist but are disabled (function 0), as on an ArduPlane using four: a
        # ground station or companion reading SERVO1..8 gets an answer for each
        for n, fn in ((1, 4), (2, 19), (3, 70), (4, 21), (5, 0), (6, 0), (7, 0), (8, 0)):
            trim = 1100 if n == 3 else 1500
            p.add(f"SERVO{n}_FUNCTION", fn, fn, fn,
                  "fixed: 4 aileron 19 elevator 70 thr 21 rudder, 0 disabled")
            p.add(f"SERVO{n}_MIN", 1100, 800, 2200, "PWM us")
            p.add(f"SERVO{n}_TRIM", trim, 800, 2200, "PWM us")
            p.add(f"SERVO{n}_MAX", 1900, 800, 2200, "PWM us")
            p.add(f"SERVO{n}_REVERSED", 0, 0, 1, "0 normal, 1 reversed")
        p.add("LIM_ROLL_CD", 4500, 0, 9000, "FBWA bank limit, centidegrees")
        p.add("LIM_PITCH_MAX", 2000, 0, 9000, "FBWA max pitch, centidegrees",
              on_set=lambda v: self._set_pitch_limits(max_cd=v))
        p.add("LIM_PITCH_MIN", -2500, -9000, 0, "FBWA min pitch, centidegrees",
              on_set=lambda v: self._set_pitch_limits(min_cd=v))
        p.add("TRIM_ARSPD_CM", round(s0.airspeed_mps * 100), 100, 50000,
              "airspeed the stabilizer holds, cm/s", on_set=self._set_trim_airspeed)
        p.add("INITIAL_MODE", MODE_MANUAL, 0, 25, "mode at boot (informational)")
        for i in range(2):  # SR0_* and SR1_* always; SRn_* for the n-th endpoint if more
            self._add_sr_params(i)
        for name, spec in self.plant.faults().items():
            p.add(name[:16], spec.default, spec.minimum, spec.maximum, spec.doc,
                  on_set=lambda v, n=name: self.plant.set_fault(n, v))
        self._set_pitch_limits()

    def _add_sr_params(self, i: int) -> None:
        if f"SR{i}_EXTRA1" in self.params:
            return
        for group, rate in SR_DEFAULTS.items():
            self.params.add(f"SR{i}_{group}", rate, 0, 50, "Hz (stream group rate)",
                            on_set=lambda v, i=i, g=group: self._sr_changed(i, g, v))

    def _set_sysid(self, v: float) -> None:
        self.sysid = int(v)
        for link in self.links:
            link.mav.srcSystem = self.sysid

    def _set_pitch_limits(self, min_cd: float | None = None, max_cd: float | None = None) -> None:
        lo = self.params["LIM_PITCH_MIN"] if min_cd is None else min_cd
        hi = self.params["LIM_PITCH_MAX"] if max_cd is None else max_cd
        self.stabilizer.pitch_limits_rad = (math.radians(lo / 100.0), math.radians(hi / 100.0))

    def _set_trim_airspeed(self, v: float) -> None:
        self.stabilizer.airspeed_ref_mps = v / 100.0

    def _rc_range(self, ch: int) -> RcRange:
        p = self.params
        return RcRange(p[f"RC{ch}_MIN"], p[f"RC{ch}_TRIM"], p[f"RC{ch}_MAX"],
                       p[f"RC{ch}_REVERSED"] >= 0.5)

    def _servo_range(self, n: int) -> RcRange:
        p = self.params
        return RcRange(p[f"SERVO{n}_MIN"], p[f"SERVO{n}_TRIM"], p[f"SERVO{n}_MAX"],
                       p[f"SERVO{n}_REVERSED"] >= 0.5)

    # ----------------------------------------------------------------- links and streams
    def _init_link(self, link: Link) -> None:
        self._add_sr_params(link.index)
        for group in STREAM_GROUPS:
            self._sr_changed(link.index, group, self.params[f"SR{link.index}_{group}"])
        self._set_interval(link, mavlink.MAVLINK_MSG_ID_HEARTBEAT, 1_000_000)  # always 1 Hz
        if self._signing_key is not None:
            self._setup_signing(link)

    def _sr_changed(self, link_index: int, group: str, rate_hz: float) -> None:
        for link in self.links:
            if link.index != link_index:
                continue
            for msgid in STREAM_GROUPS[group][1]:
                self._set_interval(link, msgid, 0 if rate_hz <= 0 else int(1e6 / rate_hz))

    def _set_interval(self, link: Link, msgid: int, interval_us: int) -> None:
        if interval_us <= 0:
            link.intervals_us.pop(msgid, None)
            link.next_due_us.pop(msgid, None)
        else:
            link.intervals_us[msgid] = interval_us
            link.next_due_us[msgid] = int(self.t_s * 1e6)

    def _default_interval_us(self, link: Link, msgid: int) -> int:
        for group, (_, msgs) in STREAM_GROUPS.items():
            if msgid in msgs:
                rate = self.params[f"SR{link.index}_{group}"]
                return 0 if rate <= 0 else int(1e6 / rate)
        return 0

    def _setup_signing(self, link: Link) -> None:
        key = self._signing_key
        link.conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=self._unsigned_cb,
                                link_id=link.index)
        mav = link.mav

        def check_signature(msgbuf: bytearray, src_system: int, src_component: int) -> bool:
            # ArduPilot order: signature first, then the timestamp (pymavlink updates the
            # stream timestamp before checking the signature, so a forged frame could block
            # the genuine stream; this does not).
            if hashlib.sha256(key + bytes(msgbuf[:-6])).digest()[:6] != bytes(msgbuf[-6:]):
                self.counters.bad_signature += 1
                self._sig_failed = True
                return False
            tlow, thigh = struct.unpack("<IH", bytes(msgbuf[-12:-6]))
            ts = tlow + (thigh << 32)
            stream = (msgbuf[-13], src_system, src_component)
            last = mav.signing.stream_timestamps.get(stream)
            if (last is not None and ts <= last) or (last is None
                                                     and ts + 6000 * 1000 < mav.signing.timestamp):
                self.counters.replayed += 1
                self._sig_failed = True
                return False
            mav.signing.stream_timestamps[stream] = ts
            mav.signing.timestamp = max(mav.signing.timestamp, ts)
            return True

        mav.check_signature = check_signature

    def _unsigned_cb(self, mav: object, msgid: int) -> bool:
        if self._sig_failed:
            self._sig_failed = False
            return msgid in UNSIGNED_ACCEPT
        if msgid in UNSIGNED_ACCEPT:
            return True
        self.counters.unsigned_rejected += 1
        return False

    # ----------------------------------------------------------------- sending
    def _send(self, link: Link, msg: object, addr: tuple | None = None) -> None:
        """Send ``msg`` on ``link``: to ``addr`` (a udpin client), or to all its peers."""
        if not link.alive:
            return
        try:
            buf = msg.pack(link.mav)
            link.mav.seq = (link.mav.seq + 1) % 256
            if link.kind == "udpin":
                targets = [addr] if addr is not None else list(link.clients)
                for a in targets:
                    link.conn.port.sendto(buf, a)
            elif link.kind == "tcpin":
                if link.conn.port is not None:
                    link.conn.port.send(buf)
            else:
                link.conn.write(buf)
        except OSError:
            self.counters.tx_errors += 1

    def _send_all(self, msg_factory: Callable[[], object]) -> None:
        for link in self.links:
            self._send(link, msg_factory())

    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT to all links (sent at the next publish)."""
        self._statustexts.append((severity, text[:50]))

    # ----------------------------------------------------------------- receiving
    def poll(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` for input, then handle what arrived within the budget."""
        socks = {}
        for link in self.links:
            if link.alive:
                for s in link.sockets():
                    socks[s] = link
        pipes = [link for link in self.links if link.alive and link.kind == "pipe"]
        if pipes:
            # an in-memory pipe has no socket to select on: wait on the first pipe, then take
            # whatever the sockets hold without waiting
            pipes[0].conn.select(max(0.0, timeout_s))
            timeout_s = 0.0
        elif not socks:
            if timeout_s > 0:
                time.sleep(timeout_s)
            return
        try:
            ready, _, _ = select.select(list(socks), [], [], max(0.0, timeout_s)) if socks \
                else ([], [], [])
        except (OSError, ValueError):
            return
        deadline = time.monotonic() + self.input_budget_s
        for link in pipes:
            self._drain(link, deadline)
        for s in ready:
            self._drain(socks[s], deadline)

    def _drain(self, link: Link, deadline: float) -> None:
        while True:
            if time.monotonic() > deadline:
                self.counters.budget_exhausted += 1
                return
            data, addr = self._recv(link)
            if data is None:
                return
            self.counters.datagrams += 1
            self._parse(link, data, addr)
            if link.kind in ("tcp", "tcpin") and len(data) < 4096:
                return

    def _recv(self, link: Link) -> tuple[bytes | None, tuple | None]:
        c = link.conn
        try:
            if link.kind == "pipe":
                return c.recv() or None, None
            if link.kind in ("udpin", "udpout"):
                data, addr = c.port.recvfrom(65535)
                if link.kind == "udpin":
                    link.clients.add(addr)
                    return data, addr
                return data, None
            if link.kind == "tcpin" and c.port is None:
                c.port, _ = c.listen.accept()
                c.port.setblocking(False)
                c.port.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                return None, None
            data = c.port.recv(4096)
            if not data:  # peer closed
                if link.kind == "tcpin":
                    c.port.close()
                    c.port = None
                    link.mav.buf = bytearray()
                    link.mav.buf_index = 0
                else:
                    link.alive = False
                return None, None
            return data, None
        except (BlockingIOError, InterruptedError):
            return None, None
        except OSError:
            if link.kind == "tcpin" and c.port is not None:
                c.port.close()
                c.port = None
            elif link.kind == "tcp":
                link.alive = False
            return None, None

    def _parse(self, link: Link, data: bytes, addr: tuple | None) -> None:
        mav = link.mav
        if link.kind in ("udpin", "udpout", "pipe") and _only_unhandled(data):
            # a datagram of whole frames none of which the vehicle acts on (the companion's
            # NAMED_VALUE_FLOAT internals, most of its traffic): not decoded, only counted
            self.counters.ignored += 1
            return
        try:
            msgs = mav.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - a parser bug must never stop the vehicle
            self.counters.parser_exceptions += 1
            msgs = []
        if link.kind in ("udpin", "udpout", "pipe"):
            # one datagram = whole frames: a truncated frame must not eat the next datagram
            if mav.buf_len() > 0:
                self.counters.truncated += 1
            mav.buf = bytearray()
            mav.buf_index = 0
            mav.expected_length = mavlink.HEADER_LEN_V1 + 2
            mav.have_prefix_error = False
        for m in msgs:
            self._count_and_handle(link, m, addr)

    def _count_and_handle(self, link: Link, m: object, addr: tuple | None) -> None:
        t = m.get_type()
        if t == "BAD_DATA":
            reason = getattr(m, "reason", "")
            if "CRC" in reason:
                self.counters.bad_crc += 1
            elif "prefix" in reason:
                self.counters.bad_prefix += 1
            elif "length" in reason:
                self.counters.bad_length += 1
            elif "signature" in reason:
                pass  # counted where the signature was checked
            else:
                self.counters.other_bad += 1
            return
        if t.startswith("UNKNOWN_"):
            self.counters.unknown_msgid += 1
            return
        self.counters.messages += 1
        try:
            self._handle(link, m, addr)
        except Exception:  # noqa: BLE001 - malformed field values must never stop the vehicle
            self.counters.parser_exceptions += 1

    def _for_us(self, target_system: int, target_component: int | None = None) -> bool:
        ok = target_system in (0, self.sysid) and (
            target_component is None or target_component in (0, mavlink.MAV_COMP_ID_AUTOPILOT1))
        if not ok:
            self.counters.not_for_us += 1
        return ok

    def _handle(self, link: Link, m: object, addr: tuple | None) -> None:
        t = m.get_type()
        if t == "RC_CHANNELS_OVERRIDE":
            self._on_override(m)
        elif t == "COMMAND_LONG":
            if self._for_us(m.target_system, m.target_component):
                params = (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)
                self._on_command(link, addr, m, m.command, params)
        elif t == "COMMAND_INT":
            if self._for_us(m.target_system, m.target_component):
                params = (m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z)
                self._on_command(link, addr, m, m.command, params)
        elif t == "SET_MODE":
            if self._for_us(m.target_system):
                res = self._set_mode_common(m.base_mode, m.custom_mode)
                self._ack(link, addr, m, mavlink.MAVLINK_MSG_ID_SET_MODE, res)
        elif t == "PARAM_REQUEST_LIST":
            if self._for_us(m.target_system, m.target_component):
                link.param_queue = list(range(len(self.params)))
        elif t == "PARAM_REQUEST_READ":
            if self._for_us(m.target_system, m.target_component):
                self._on_param_read(link, addr, m)
        elif t == "PARAM_SET":
            if self._for_us(m.target_system, m.target_component):
                self._on_param_set(m)
        elif t == "REQUEST_DATA_STREAM":
            if self._for_us(m.target_system, m.target_component):
                self._on_request_data_stream(link, m)

    # ----------------------------------------------------------------- handlers
    def _on_override(self, m: object) -> None:
        if m.get_srcSystem() != int(self.params["SYSID_MYGCS"]):
            self.counters.overrides_wrong_sysid += 1
            return
        if not self._for_us(m.target_system, m.target_component):
            return
        raw = [getattr(m, f"chan{i}_raw", 0) for i in range(1, 19)]
        self.overrides.apply(raw, self.t_s)
        self.last_rc_s = self.t_s
        self.counters.overrides_accepted += 1
        self.answers_since_publish += 1

    def _ack(self, link: Link, addr: tuple | None, m: object, command: int, result: int) -> None:
        self._send(link, link.mav.command_ack_encode(
            command, result, 0, 0, m.get_srcSystem(), m.get_srcComponent()), addr)

    def _on_command(self, link: Link, addr: tuple | None, m: object, cmd: int,
                    p: tuple[float, ...]) -> None:
        if cmd == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            res = self._arm_disarm(p[0], p[1])
        elif cmd == mavlink.MAV_CMD_DO_SET_MODE:
            res = self._set_mode_common(int(p[0]) if math.isfinite(p[0]) else 0,
                                        int(p[1]) if math.isfinite(p[1]) else -1)
        elif cmd == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            res = self._message_interval(link, p[0], p[1])
        elif cmd == mavlink.MAV_CMD_REQUEST_MESSAGE:
            res = self._request_message(link, addr, p[0])
        elif cmd == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            res = self._request_message(link, addr, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        else:
            res = mavlink.MAV_RESULT_UNSUPPORTED
        self._ack(link, addr, m, cmd, res)

    def is_flying(self) -> bool:
        """Armed and airborne (AP_Arming_Plane refuses an unforced disarm then)."""
        s = self._last_state or self.plant.state()
        return self.armed and s.alt_agl_m > 5.0 and s.airspeed_mps > 5.0

    def _arm_disarm(self, p1: float, p2: float) -> int:
        if p1 == 1.0:
            if not self.armed:
                self.armed = True
                self.statustext(mavlink.MAV_SEVERITY_INFO, "Throttle armed")
            return mavlink.MAV_RESULT_ACCEPTED
        if p1 == 0.0:
            if not self.armed:
                return mavlink.MAV_RESULT_ACCEPTED
            if self.is_flying() and p2 != FORCE_ARM_MAGIC:
                self.statustext(mavlink.MAV_SEVERITY_WARNING, "Disarm: still flying")
                return mavlink.MAV_RESULT_FAILED
            self.armed = False
            self.statustext(mavlink.MAV_SEVERITY_INFO, "Throttle disarmed")
            return mavlink.MAV_RESULT_ACCEPTED
        return mavlink.MAV_RESULT_UNSUPPORTED

    def _set_mode_common(self, base_mode: int, custom_mode: int) -> int:
        if not base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return mavlink.MAV_RESULT_UNSUPPORTED
        if custom_mode not in FLOWN_MODES:
            name = PLANE_MODES.get(custom_mode)
            self.statustext(mavlink.MAV_SEVERITY_WARNING,
                            f"Mode {name} not available" if name else f"No such mode {custom_mode}")
            return mavlink.MAV_RESULT_FAILED
        self.set_mode(custom_mode)
        return mavlink.MAV_RESULT_ACCEPTED

    def set_mode(self, mode: int) -> None:
        """Enter MANUAL or FBWA (ValueError for any other number)."""
        if mode not in FLOWN_MODES:
            raise ValueError(f"mode {mode} is not flown by the fake vehicle (MANUAL=0, FBWA=5)")
        if mode != self.mode:
            self.mode = mode
            self.stabilizer.reset()
            self.statustext(mavlink.MAV_SEVERITY_INFO, PLANE_MODES[mode])

    def _message_interval(self, link: Link, msgid_f: float, interval_f: float) -> int:
        if not (math.isfinite(msgid_f) and math.isfinite(interval_f)):
            return mavlink.MAV_RESULT_DENIED
        msgid, interval_us = int(msgid_f), int(interval_f)
        if msgid not in SENDABLE or msgid == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
            return mavlink.MAV_RESULT_DENIED
        if interval_us == 0:
            interval_us = self._default_interval_us(link, msgid)
        elif interval_us < 0:
            interval_us = 0
        self._set_interval(link, msgid, max(0, interval_us))
        return mavlink.MAV_RESULT_ACCEPTED

    def _request_message(self, link: Link, addr: tuple | None, msgid_f: float) -> int:
        if not math.isfinite(msgid_f) or int(msgid_f) not in SENDABLE:
            return mavlink.MAV_RESULT_FAILED
        state = self._last_state or self.plant.state()
        self._send(link, self._make(link, int(msgid_f), state), addr)
        return mavlink.MAV_RESULT_ACCEPTED

    def _param_value(self, link: Link, name: str, index: int) -> object:
        return link.mav.param_value_encode(name.encode(), self.params[name],
                                           mavlink.MAV_PARAM_TYPE_REAL32, len(self.params),
                                           index if index >= 0 else UINT16_MAX)

    def _on_param_read(self, link: Link, addr: tuple | None, m: object) -> None:
        if m.param_index >= 0:
            name = self.params.name_at(m.param_index)
        else:
            pid = m.param_id.decode("ascii", "replace") if isinstance(m.param_id, bytes) \
                else m.param_id
            name = pid.rstrip("\x00")
        if name is None or name not in self.params:
            return  # ArduPilot stays silent for unknown parameters
        self._send(link, self._param_value(link, name, self.params.index(name)), addr)

    def _on_param_set(self, m: object) -> None:
        pid = m.param_id.decode("ascii", "replace") if isinstance(m.param_id, bytes) \
            else m.param_id
        name = pid.rstrip("\x00")
        if name not in self.params:
            return
        self.params.set(name, float(m.param_value))  # refused: the unchanged value goes back
        for link in self.links:  # GCS::send_parameter_value: all links, index -1
            self._send(link, self._param_value(link, name, -1))

    def _on_request_data_stream(self, link: Link, m: object) -> None:
        rate = 0 if m.start_stop == 0 else int(m.req_message_rate)
        rate = max(0, min(50, rate))
        for group, (stream_id, _) in STREAM_GROUPS.items():
            if m.req_stream_id in (mavlink.MAV_DATA_STREAM_ALL, stream_id) and \
                    group not in ("PARAMS", "ADSB"):
                self.params.set(f"SR{link.index}_{group}", rate)

    # ----------------------------------------------------------------- control
    def overridden(self, fn: str) -> int | None:
        """The PWM override in force on the channel RCMAP_<fn> names, or None."""
        ch = int(self.params[f"RCMAP_{fn}"])
        return self.overrides.active(ch, self.t_s, self.params["RC_OVERRIDE_TIME"])

    def controls(self, state: AircraftState, dt_s: float) -> Controls:
        """Commands for the next frame from mode, overrides and the stabilizer."""
        self._last_state = state
        pwm = {fn: self.overridden(fn) for fn in ("ROLL", "PITCH", "THROTTLE", "YAW")}
        rng = {fn: self._rc_range(int(self.params[f"RCMAP_{fn}"])) for fn in pwm}
        norm = {
            fn: None if v is None else (pwm_to_range(v, rng[fn]) if fn == "THROTTLE"
                                        else pwm_to_angle(v, rng[fn]))
            for fn, v in pwm.items()
        }
        st = self.stabilizer
        if self.mode == MODE_FBWA:
            roll_dem = 0.0
            if norm["ROLL"] is not None:
                roll_dem = norm["ROLL"] * math.radians(self.params["LIM_ROLL_CD"] / 100.0)
            pitch_dem = None
            if norm["PITCH"] is not None:
                lim = self.params["LIM_PITCH_MAX"] if norm["PITCH"] > 0 \
                    else -self.params["LIM_PITCH_MIN"]
                pitch_dem = norm["PITCH"] * math.radians(lim / 100.0)
            d = Demands(roll_rad=roll_dem, pitch_rad=pitch_dem, throttle=norm["THROTTLE"],
                        rudder_input=norm["YAW"] or 0.0, armed=self.armed)
            out = st.step(state, d, dt_s)
        else:  # MANUAL: overridden channels drive the surfaces, the stabilizer holds the rest
            # no integrator wind-up on an axis the companion flies; the altitude to hold is
            # the one at the moment the stabilizer gets the pitch axis back
            for fn, reset in (("ROLL", st.reset_roll), ("PITCH", st.reset_pitch),
                              ("THROTTLE", st.reset_speed)):
                if norm[fn] is not None:
                    reset()
            held = st.step(state, Demands(armed=self.armed), dt_s)
            out = Controls(
                aileron=held.aileron if norm["ROLL"] is None else norm["ROLL"],
                elevator=held.elevator if norm["PITCH"] is None else norm["PITCH"],
                rudder=held.rudder if norm["YAW"] is None else norm["YAW"],
                throttle=held.throttle if norm["THROTTLE"] is None else norm["THROTTLE"],
            )
        if not self.armed:
            out = Controls(out.aileron, out.elevator, out.rudder, 0.0)
        self.applied = out
        return out

    # ----------------------------------------------------------------- publishing
    def publish(self, state: AircraftState, t_s: float) -> None:
        """Send what is due at sim time ``t_s`` on every link (and queued replies)."""
        self.t_s = t_s
        self._last_state = state
        self.answers_since_publish = 0
        t_us = int(round(t_s * 1e6))
        half = self.frame_us // 2
        texts, self._statustexts = self._statustexts, []
        for link in self.links:
            if not link.alive:
                continue
            for sev, text in texts:
                self._send(link, link.mav.statustext_encode(sev, text.encode()))
            for msgid, interval in list(link.intervals_us.items()):
                due = link.next_due_us.get(msgid, t_us)
                if t_us + half >= due:
                    self._send(link, self._make(link, msgid, state))
                    due += interval
                    if due + half <= t_us:
                        due = t_us + interval
                    link.next_due_us[msgid] = due
            for _ in range(min(len(link.param_queue), 25)):
                i = link.param_queue.pop(0)
                name = self.params.name_at(i)
                if name is not None:
                    self._send(link, self._param_value(link, name, i))
        self._publish_truth(t_s)

    def _publish_truth(self, t_s: float) -> None:
        """The plant's truth for reviews, as SITL does: every fault in force as
        NAMED_VALUE_FLOAT (its SIM_* name without ``SIM_``: AIL_LOSS, ACT_DELAY, ...), and the
        true sideslip, angle of attack and true airspeed (T_BETA, T_ALPHA rad; T_TAS m/s),
        once a second of sim time and at once when a fault changes."""
        truth = self.plant.truth()
        faults = {name: truth[name] for name in self.plant.faults() if name in truth}
        if int(t_s) == self._truth_second and faults == self._truth_faults:
            return
        self._truth_second, self._truth_faults = int(t_s), faults
        boot_ms = int(round(t_s * 1000)) & 0xFFFFFFFF
        values = {name.removeprefix("SIM_")[:10]: v for name, v in faults.items()}
        values.update(T_BETA=truth.get("beta_rad", math.nan),
                      T_ALPHA=truth.get("alpha_rad", math.nan),
                      T_TAS=truth.get("airspeed_tas_mps", math.nan))
        for link in self.links:
            if link.alive:
                for name, v in values.items():
                    self._send(link, link.mav.named_value_float_encode(boot_ms, name.encode(),
                                                                       float(v)))

    def _make(self, link: Link, msgid: int, s: AircraftState) -> object:
        mav = link.mav
        boot_ms = int(round(self.t_s * 1000)) & 0xFFFFFFFF
        usec = int(round(self.t_s * 1e6))
        M = mavlink
        if msgid == M.MAVLINK_MSG_ID_HEARTBEAT:
            base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
            if self.mode != MODE_MANUAL:
                base |= M.MAV_MODE_FLAG_STABILIZE_ENABLED
            if self.armed:
                base |= M.MAV_MODE_FLAG_SAFETY_ARMED
            status = M.MAV_STATE_ACTIVE if self.is_flying() else M.MAV_STATE_STANDBY
            return mav.heartbeat_encode(M.MAV_TYPE_FIXED_WING, M.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                        base, self.mode, status)
        if msgid == M.MAVLINK_MSG_ID_ATTITUDE:
            yaw = math.atan2(math.sin(s.yaw_rad), math.cos(s.yaw_rad))
            return mav.attitude_encode(boot_ms, s.roll_rad, s.pitch_rad, yaw,
                                       s.p_rps, s.q_rps, s.r_rps)
        if msgid == M.MAVLINK_MSG_ID_VFR_HUD:
            hdg = int(round(math.degrees(s.yaw_rad))) % 360
            return mav.vfr_hud_encode(s.airspeed_mps, s.groundspeed_mps, hdg,
                                      int(round(self.applied.throttle * 100)), s.alt_msl_m,
                                      s.climb_mps)
        if msgid == M.MAVLINK_MSG_ID_SIMSTATE:
            t = self.plant.truth()
            return mav.simstate_encode(
                t["roll_rad"], t["pitch_rad"], t["yaw_rad"], s.ax_mps2, s.ay_mps2, s.az_mps2,
                t["p_rps"], t["q_rps"], t["r_rps"], _deg7(s.lat_deg), _deg7(s.lon_deg))
        if msgid == M.MAVLINK_MSG_ID_AOA_SSA:
            return mav.aoa_ssa_encode(usec, math.degrees(s.alpha_rad), math.degrees(s.beta_rad))
        if msgid == M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            hdg = int(round(math.degrees(s.yaw_rad) * 100)) % 36000
            return mav.global_position_int_encode(
                boot_ms, _deg7(s.lat_deg), _deg7(s.lon_deg), _i32(s.alt_msl_m * 1000),
                _i32((s.alt_msl_m - self.home[2]) * 1000), _i16(s.v_north_mps * 100),
                _i16(s.v_east_mps * 100), _i16(s.v_down_mps * 100), hdg)
        if msgid == M.MAVLINK_MSG_ID_GPS_RAW_INT:
            cog = math.degrees(math.atan2(s.v_east_mps, s.v_north_mps)) % 360.0
            return mav.gps_raw_int_encode(
                usec, M.GPS_FIX_TYPE_3D_FIX, _deg7(s.lat_deg), _deg7(s.lon_deg),
                _i32(s.alt_msl_m * 1000), 121, 200, _u16(s.groundspeed_mps * 100),
                int(cog * 100) % 36000, 10)
        if msgid in (M.MAVLINK_MSG_ID_SCALED_IMU, M.MAVLINK_MSG_ID_RAW_IMU):
            acc = [_i16(a / 9.80665 * 1000.0) for a in (s.ax_mps2, s.ay_mps2, s.az_mps2)]
            gyr = [_i16(w * 1000.0) for w in (s.p_rps, s.q_rps, s.r_rps)]
            mag = [_i16(v * 1000.0) for v in _body_mag_gauss(s)]
            if msgid == M.MAVLINK_MSG_ID_SCALED_IMU:
                return mav.scaled_imu_encode(boot_ms, *acc, *gyr, *mag, 4500)
            return mav.raw_imu_encode(usec, *acc, *gyr, *mag, 0, 4500)
        if msgid == M.MAVLINK_MSG_ID_SYS_STATUS:
            present = SENSOR_ALWAYS | SENSOR_CONTROLLERS | M.MAV_SYS_STATUS_SENSOR_BATTERY \
                | M.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
            enabled = SENSOR_ALWAYS | M.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
            health = SENSOR_ALWAYS | M.MAV_SYS_STATUS_SENSOR_BATTERY
            if self.mode != MODE_MANUAL:
                ctl = M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL \
                    | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                enabled |= ctl
                health |= ctl
            if self.t_s - self.last_rc_s < 0.2:
                health |= M.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
            return mav.sys_status_encode(present, enabled, health, 100, 12600, -1, -1,
                                         0, 0, 0, 0, 0, 0)
        if msgid == M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW:
            c = self.applied
            sv = [angle_to_pwm(c.aileron, self._servo_range(1)),
                  angle_to_pwm(c.elevator, self._servo_range(2)),
                  range_to_pwm(c.throttle, self._servo_range(3)),
                  angle_to_pwm(c.rudder, self._servo_range(4)), 0, 0, 0, 0]
            return mav.servo_output_raw_encode(usec & 0xFFFFFFFF, 0, *sv)
        if msgid == M.MAVLINK_MSG_ID_RC_CHANNELS:
            t_out = self.params["RC_OVERRIDE_TIME"]
            ch = [self.overrides.active(i, self.t_s, t_out) or 0 for i in range(1, 19)]
            count = max((i + 1 for i, v in enumerate(ch) if v), default=0)
            return mav.rc_channels_encode(boot_ms, count, *ch, 255 if count else 0)
        if msgid == M.MAVLINK_MSG_ID_HOME_POSITION:
            lat, lon, alt = self.home
            return mav.home_position_encode(_deg7(lat), _deg7(lon), _i32(alt * 1000), 0.0, 0.0,
                                            0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, usec)
        if msgid == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            caps = (M.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT)
            version = (4 << 24) | (5 << 16) | (0 << 8) | M.FIRMWARE_VERSION_TYPE_OFFICIAL
            return mav.autopilot_version_encode(caps, version, 0, 0, 0, list(b"fakeveh\0"),
                                                [0] * 8, [0] * 8, 0, 0, self.sysid)
        raise ValueError(f"message id {msgid} is not produced by the fake vehicle")

    # ----------------------------------------------------------------- shutdown
    def close(self) -> None:
        """Close every endpoint (idempotent)."""
        for link in self.links:
            try:
                link.conn.close()
            except OSError:
                pass
            link.alive = False


HANDLED_IDS = frozenset({
    mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE,
    mavlink.MAVLINK_MSG_ID_COMMAND_LONG, mavlink.MAVLINK_MSG_ID_COMMAND_INT,
    mavlink.MAVLINK_MSG_ID_SET_MODE, mavlink.MAVLINK_MSG_ID_PARAM_REQUEST_LIST,
    mavlink.MAVLINK_MSG_ID_PARAM_REQUEST_READ, mavlink.MAVLINK_MSG_ID_PARAM_SET,
    mavlink.MAVLINK_MSG_ID_REQUEST_DATA_STREAM})
"""The messages the vehicle decodes: those it acts on, and HEARTBEAT (a peer is there)."""


def _only_unhandled(data: bytes) -> bool:
    """True if ``data`` is one or more whole MAVLink frames (by their headers) whose ids are all
    outside ``HANDLED_IDS``; anything else (a handled id, garbage, a cut frame) goes to the
    parser, which checks and counts it."""
    i, size = 0, len(data)
    while i < size:
        if data[i] == 0xFD and i + 10 <= size:
            msgid = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
            i += 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)
        elif data[i] == 0xFE and i + 6 <= size:
            msgid = data[i + 5]
            i += 8 + data[i + 1]
        else:
            return False
        if msgid in HANDLED_IDS or i > size:
            return False
    return size > 0


def _deg7(deg: float) -> int:
    return _i32(deg * 1e7)


def _i32(v: float) -> int:
    return int(max(-2**31, min(2**31 - 1, round(v)))) if math.isfinite(v) else 0


def _i16(v: float) -> int:
    return int(max(-32768, min(32767, round(v)))) if math.isfinite(v) else 0


def _u16(v: float) -> int:
    return int(max(0, min(65534, round(v)))) if math.isfinite(v) else 0


EARTH_FIELD_NED_GAUSS = (0.23, 0.05, -0.52)  # about Canberra (ArduPilot SITL home): S hemisphere


def _body_mag_gauss(s: AircraftState) -> tuple[float, float, float]:
    """The earth field rotated into body axes (ZYX Euler), for the magnetometer fields."""
    cr, sr = math.cos(s.roll_rad), math.sin(s.roll_rad)
    cp, sp = math.cos(s.pitch_rad), math.sin(s.pitch_rad)
    cy, sy = math.cos(s.yaw_rad), math.sin(s.yaw_rad)
    n, e, d = EARTH_FIELD_NED_GAUSS
    x = cp * cy * n + cp * sy * e - sp * d
    y = (sr * sp * cy - cr * sy) * n + (sr * sp * sy + cr * cy) * e + sr * cp * d
    z = (cr * sp * cy + sr * sy) * n + (cr * sp * sy - sr * cy) * e + cr * cp * d
    return x, y, z
