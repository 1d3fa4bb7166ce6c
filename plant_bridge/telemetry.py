"""The message encoder of the fake vehicle (ArduPilot's ``send_*``): one function per message,
giving its fields (``Link.send_fields`` packs them).

SYS_STATUS bits as ``GCS::update_sensor_status_flags`` + ``GCS_Plane``: gyro, accel, mag, baro,
GPS, airspeed, AHRS, battery (present), motor outputs, pre-arm, RC receiver (healthy while RC
input, i.e. an override, arrived in the last 200 ms), rate control and attitude stabilization
enabled in every mode but MANUAL. The geofence is neither present nor enabled but healthy, as
ArduPilot reports a fence that has not failed (AC_Fence ``sys_status_failed``): a ground station
that watches the health bit (MAVProxy's fence module) sees no breach.

HEARTBEAT: MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_ARDUPILOTMEGA, custom_mode = ArduPlane mode
number, base_mode = CUSTOM_MODE_ENABLED | MANUAL_INPUT_ENABLED (stick mixing) |
STABILIZE_ENABLED (every mode but MANUAL) | SAFETY_ARMED; system_status STANDBY disarmed, ACTIVE
armed (flying).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol

from plant_bridge.aircraft import AircraftState, Controls
from plant_bridge.mavlink_wire import mavlink
from plant_bridge.modes import MODE_MANUAL
from plant_bridge.rc import RcRange, angle_to_pwm, range_to_pwm

M = mavlink

SENSOR_ALWAYS = (
    M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | M.MAV_SYS_STATUS_SENSOR_3D_MAG | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
    | M.MAV_SYS_STATUS_AHRS | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | M.MAV_SYS_STATUS_PREARM_CHECK
)
SENSOR_CONTROLLERS = (
    M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | M.MAV_SYS_STATUS_SENSOR_YAW_POSITION | M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
)
EARTH_FIELD_NED_GAUSS = (0.23, 0.05, -0.52)  # about Canberra (ArduPilot SITL home): S hemisphere


class VehicleView(Protocol):
    """What the encoder reads of the vehicle."""

    t_s: float
    mode: int
    armed: bool
    sysid: int
    applied: Controls
    home: tuple[float, float, float]
    last_rc_s: float

    def is_flying(self) -> bool: ...
    def truth(self) -> dict[str, float]: ...
    def servo_ranges(self) -> dict[int, RcRange]: ...
    def rc_in_all(self) -> list[int]: ...


Encoder = Callable[[VehicleView, AircraftState], tuple]
"""The fields of one message (the arguments of its pymavlink encoder, in their order)."""


def _heartbeat(v: VehicleView, s: AircraftState) -> tuple:
    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if v.mode != MODE_MANUAL:
        base |= M.MAV_MODE_FLAG_STABILIZE_ENABLED
    if v.armed:
        base |= M.MAV_MODE_FLAG_SAFETY_ARMED
    status = M.MAV_STATE_ACTIVE if v.is_flying() else M.MAV_STATE_STANDBY
    return M.MAV_TYPE_FIXED_WING, M.MAV_AUTOPILOT_ARDUPILOTMEGA, base, v.mode, status, 3


def _attitude(v: VehicleView, s: AircraftState) -> tuple:
    yaw = math.atan2(math.sin(s.yaw_rad), math.cos(s.yaw_rad))
    return _boot_ms(v), s.roll_rad, s.pitch_rad, yaw, s.p_rps, s.q_rps, s.r_rps


def _vfr_hud(v: VehicleView, s: AircraftState) -> tuple:
    hdg = int(round(math.degrees(s.yaw_rad))) % 360
    return (s.airspeed_mps, s.groundspeed_mps, hdg, int(round(v.applied.throttle * 100)),
            s.alt_msl_m, s.climb_mps)


def _simstate(v: VehicleView, s: AircraftState) -> tuple:
    t = v.truth()
    return (
        t["roll_rad"], t["pitch_rad"], t["yaw_rad"], s.ax_mps2, s.ay_mps2, s.az_mps2,
        t["p_rps"], t["q_rps"], t["r_rps"], _deg7(s.lat_deg), _deg7(s.lon_deg))


def _aoa_ssa(v: VehicleView, s: AircraftState) -> tuple:
    return _usec(v), math.degrees(s.alpha_rad), math.degrees(s.beta_rad)


def _global_position_int(v: VehicleView, s: AircraftState) -> tuple:
    hdg = int(round(math.degrees(s.yaw_rad) * 100)) % 36000
    return (
        _boot_ms(v), _deg7(s.lat_deg), _deg7(s.lon_deg), _i32(s.alt_msl_m * 1000),
        _i32((s.alt_msl_m - v.home[2]) * 1000), _i16(s.v_north_mps * 100),
        _i16(s.v_east_mps * 100), _i16(s.v_down_mps * 100), hdg)


def _gps_raw_int(v: VehicleView, s: AircraftState) -> tuple:
    cog = math.degrees(math.atan2(s.v_east_mps, s.v_north_mps)) % 360.0
    return (
        _usec(v), M.GPS_FIX_TYPE_3D_FIX, _deg7(s.lat_deg), _deg7(s.lon_deg),
        _i32(s.alt_msl_m * 1000), 121, 200, _u16(s.groundspeed_mps * 100),
        int(cog * 100) % 36000, 10)


def _imu_fields(s: AircraftState) -> list[int]:
    acc = [_i16(a / 9.80665 * 1000.0) for a in (s.ax_mps2, s.ay_mps2, s.az_mps2)]
    gyr = [_i16(w * 1000.0) for w in (s.p_rps, s.q_rps, s.r_rps)]
    mag = [_i16(x * 1000.0) for x in _body_mag_gauss(s)]
    return acc + gyr + mag


def _scaled_imu(v: VehicleView, s: AircraftState) -> tuple:
    return _boot_ms(v), *_imu_fields(s), 4500


def _raw_imu(v: VehicleView, s: AircraftState) -> tuple:
    return _usec(v), *_imu_fields(s), 0, 4500


def _sys_status(v: VehicleView, s: AircraftState) -> tuple:
    present = SENSOR_ALWAYS | SENSOR_CONTROLLERS | M.MAV_SYS_STATUS_SENSOR_BATTERY \
        | M.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
    enabled = SENSOR_ALWAYS | M.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
    health = SENSOR_ALWAYS | M.MAV_SYS_STATUS_SENSOR_BATTERY | M.MAV_SYS_STATUS_GEOFENCE
    if v.mode != MODE_MANUAL:
        ctl = M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL \
            | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
        enabled |= ctl
        health |= ctl
    if v.t_s - v.last_rc_s < 0.2:
        health |= M.MAV_SYS_STATUS_SENSOR_RC_RECEIVER
    return present, enabled, health, 100, 12600, -1, -1, 0, 0, 0, 0, 0, 0


def _servo_output_raw(v: VehicleView, s: AircraftState) -> tuple:
    c, servo = v.applied, v.servo_ranges()
    return (_usec(v) & 0xFFFFFFFF, 0, angle_to_pwm(c.aileron, servo[1]),
            angle_to_pwm(c.elevator, servo[2]), range_to_pwm(c.throttle, servo[3]),
            angle_to_pwm(c.rudder, servo[4]), 0, 0, 0, 0)


def _rc_channels(v: VehicleView, s: AircraftState) -> tuple:
    ch = v.rc_in_all()
    count = max((i + 1 for i, x in enumerate(ch) if x), default=0)
    return _boot_ms(v), count, *ch, 255 if count else 0


def _home_position(v: VehicleView, s: AircraftState) -> tuple:
    lat, lon, alt = v.home
    return (_deg7(lat), _deg7(lon), _i32(alt * 1000), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
            0.0, 0.0, 0.0, _usec(v))


def _autopilot_version(v: VehicleView, s: AircraftState) -> tuple:
    caps = (M.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
            | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT)
    version = (4 << 24) | (5 << 16) | (0 << 8) | M.FIRMWARE_VERSION_TYPE_OFFICIAL
    return caps, version, 0, 0, 0, list(b"fakeveh\0"), [0] * 8, [0] * 8, 0, 0, v.sysid


ENCODERS: dict[int, Encoder] = {
    M.MAVLINK_MSG_ID_HEARTBEAT: _heartbeat,
    M.MAVLINK_MSG_ID_ATTITUDE: _attitude,
    M.MAVLINK_MSG_ID_VFR_HUD: _vfr_hud,
    M.MAVLINK_MSG_ID_SIMSTATE: _simstate,
    M.MAVLINK_MSG_ID_AOA_SSA: _aoa_ssa,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: _global_position_int,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: _gps_raw_int,
    M.MAVLINK_MSG_ID_SCALED_IMU: _scaled_imu,
    M.MAVLINK_MSG_ID_RAW_IMU: _raw_imu,
    M.MAVLINK_MSG_ID_SYS_STATUS: _sys_status,
    M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: _servo_output_raw,
    M.MAVLINK_MSG_ID_RC_CHANNELS: _rc_channels,
    M.MAVLINK_MSG_ID_HOME_POSITION: _home_position,
    M.MAVLINK_MSG_ID_AUTOPILOT_VERSION: _autopilot_version,
}


def fields(msgid: int, v: VehicleView, s: AircraftState) -> tuple:
    """The fields of message ``msgid`` of the vehicle ``v`` in state ``s``."""
    encoder = ENCODERS.get(msgid)
    if encoder is None:
        raise ValueError(f"message id {msgid} is not produced by the fake vehicle")
    return encoder(v, s)


def truth_values(truth: dict[str, float], fault_names: tuple[str, ...]) -> dict[str, float]:
    """The plant's truth as SITL reports it (NAMED_VALUE_FLOAT names and values): every fault
    in force by its SIM_* name without ``SIM_`` (AIL_LOSS, ACT_DELAY, ...), and the true
    sideslip, angle of attack and true airspeed (T_BETA, T_ALPHA rad; T_TAS m/s)."""
    values = {name.removeprefix("SIM_")[:10]: truth[name] for name in fault_names
              if name in truth}
    values.update(T_BETA=truth.get("beta_rad", math.nan), T_ALPHA=truth.get("alpha_rad", math.nan),
                  T_TAS=truth.get("airspeed_tas_mps", math.nan))
    return values


def _boot_ms(v: VehicleView) -> int:
    return int(round(v.t_s * 1000)) & 0xFFFFFFFF


def _usec(v: VehicleView) -> int:
    return int(round(v.t_s * 1e6))


def _deg7(deg: float) -> int:
    return _i32(deg * 1e7)


def _i32(v: float) -> int:
    return int(max(-2**31, min(2**31 - 1, round(v)))) if math.isfinite(v) else 0


def _i16(v: float) -> int:
    return int(max(-32768, min(32767, round(v)))) if math.isfinite(v) else 0


def _u16(v: float) -> int:
    return int(max(0, min(65534, round(v)))) if math.isfinite(v) else 0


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
