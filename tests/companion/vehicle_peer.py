"""A scripted MAVLink vehicle for the companion's tests (run as a separate process).

It speaks like ArduPlane where the companion looks (heartbeat armed in MANUAL, the five
telemetry streams at 50 Hz, PARAM_VALUE answers, SERVO_OUTPUT_RAW and RC_CHANNELS showing the
overrides of sysid SYSID_MYGCS) and records what the companion sends:
    python vehicle_peer.py PORT SYSID_MYGCS SECONDS NAN_FROM_S OUT.json
From NAN_FROM_S on, ATTITUDE carries a NaN roll. It also plays a ground station (sysid 255,
compid 190) behind the vehicle's address, as a GCS routed by the autopilot is, sending
DO_CHANGE_SPEED 30 m/s (allowed) and 500 m/s (refused) to the companion once its first
override has arrived.
"""

import json
import math
import os
import sys
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

port, mygcs, seconds, nan_from, out = (int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3]),
                                       float(sys.argv[4]), sys.argv[5])
veh = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=1,
                                 source_component=1, dialect="ardupilotmega")
gcs = mavutil.mavlink.MAVLink(veh, srcSystem=255, srcComponent=190)
M = mavutil.mavlink
params = {"SYSID_MYGCS": float(mygcs), "RC_OVERRIDE_TIME": 3.0}
record = {"overrides": [], "acks": [], "statustext": []}
TRIM_PWM = [1500, 1450, 1600, 1500]
servo = list(TRIM_PWM)  # what the servos are driven with: our overrides if obeyed
t0 = time.monotonic()
k = 0
sent_speed = False
while time.monotonic() - t0 < seconds:
    t = k * 0.02
    ms = int(t * 1000)
    veh.mav.heartbeat_send(M.MAV_TYPE_FIXED_WING, M.MAV_AUTOPILOT_ARDUPILOTMEGA,
                           M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_SAFETY_ARMED,
                           0, M.MAV_STATE_ACTIVE)
    roll = math.nan if t >= nan_from else 0.05
    veh.mav.attitude_send(ms, roll, 0.05, 0.0, 0.0, 0.0, 0.0)
    veh.mav.vfr_hud_send(50.0, 50.0, 0, 60, 1000.0, 0.0)
    veh.mav.aoa_ssa_send(ms * 1000, 3.0, 0.0)
    veh.mav.global_position_int_send(ms, 0, 0, 1000000, 900000, 0, 0, 0, 0)
    veh.mav.servo_output_raw_send(ms * 1000, 0, *servo, 0, 0, 0, 0)
    if k % 5 == 0:  # RC input after overrides, 10 Hz
        rc = [s if s != TRIM_PWM[i] else 0 for i, s in enumerate(servo)]
        veh.mav.rc_channels_send(ms, 4, *rc, *([0] * 14), 255)
    if record["overrides"] and not sent_speed:  # the companion is up and flying
        sent_speed = True
        for speed in (30.0, 500.0):
            gcs.command_long_send(255, 191, M.MAV_CMD_DO_CHANGE_SPEED, 0, 0, speed, -1,
                                      0, 0, 0, 0)
    deadline = t0 + (k + 1) * 0.02
    while time.monotonic() < deadline:
        msg = veh.recv_match(blocking=False)
        if msg is None:
            time.sleep(0.001)
            continue
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_READ" and msg.param_id in params:
            veh.mav.param_value_send(msg.param_id.encode(), params[msg.param_id], 9, 2, 0)
        elif kind == "RC_CHANNELS_OVERRIDE":
            chans = [getattr(msg, f"chan{i}_raw") for i in range(1, 9)]
            record["overrides"].append([time.monotonic() - t0, t] + chans)
            if msg.get_srcSystem() == mygcs:  # ArduPilot obeys SYSID_MYGCS only
                for i, c in enumerate(chans[:4]):
                    if c == 0:
                        servo[i] = TRIM_PWM[i]
                    elif c != 65535:
                        servo[i] = c
        elif kind == "COMMAND_ACK" and msg.target_system == 255:
            record["acks"].append([msg.command, msg.result])
        elif kind == "STATUSTEXT":
            record["statustext"].append([t, msg.text])
    k += 1
with open(out, "w") as f:
    json.dump(record, f)
