"""Modes and arming of the fake vehicle, as ArduPlane answers them.

MANUAL (0) and FBWA (5) are flown; every other mode number is refused with MAV_RESULT_FAILED, as
ArduPilot's ``_set_mode_common`` answers a failed ``set_mode``; a base_mode without
CUSTOM_MODE_ENABLED gets UNSUPPORTED. ARM_DISARM: arm when armed: ACCEPTED; disarm while flying
without force 21196: FAILED, as AP_Arming_Plane; param1 not 0/1: UNSUPPORTED.
"""

from __future__ import annotations

from collections.abc import Callable

from plant_bridge.mavlink_wire import mavlink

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

StatusText = Callable[[int, str], None]
"""Queue one STATUSTEXT (severity, text)."""


class ModesAndArming:
    """The vehicle's mode and arming state; every change is announced by STATUSTEXT."""

    def __init__(self, mode: int, armed: bool, statustext: StatusText,
                 on_mode_change: Callable[[], None], is_airborne: Callable[[], bool]) -> None:
        if mode not in FLOWN_MODES:
            raise ValueError(f"start mode must be MANUAL (0) or FBWA (5), got {mode}")
        self.mode = mode
        self.armed = bool(armed)
        self._statustext = statustext
        self._on_mode_change = on_mode_change
        self._is_airborne = is_airborne

    def is_flying(self) -> bool:
        """Armed and airborne (AP_Arming_Plane refuses an unforced disarm then)."""
        return self.armed and self._is_airborne()

    def arm_disarm(self, p1: float, p2: float) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM: the MAV_RESULT."""
        if p1 == 1.0:
            if not self.armed:
                self.armed = True
                self._statustext(mavlink.MAV_SEVERITY_INFO, "Throttle armed")
            return mavlink.MAV_RESULT_ACCEPTED
        if p1 == 0.0:
            if not self.armed:
                return mavlink.MAV_RESULT_ACCEPTED
            if self.is_flying() and p2 != FORCE_ARM_MAGIC:
                self._statustext(mavlink.MAV_SEVERITY_WARNING, "Disarm: still flying")
                return mavlink.MAV_RESULT_FAILED
            self.armed = False
            self._statustext(mavlink.MAV_SEVERITY_INFO, "Throttle disarmed")
            return mavlink.MAV_RESULT_ACCEPTED
        return mavlink.MAV_RESULT_UNSUPPORTED

    def set_mode_common(self, base_mode: int, custom_mode: int) -> int:
        """SET_MODE / MAV_CMD_DO_SET_MODE: the MAV_RESULT."""
        if not base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return mavlink.MAV_RESULT_UNSUPPORTED
        if custom_mode not in FLOWN_MODES:
            name = PLANE_MODES.get(custom_mode)
            text = f"Mode {name} not available" if name else f"No such mode {custom_mode}"
            self._statustext(mavlink.MAV_SEVERITY_WARNING, text)
            return mavlink.MAV_RESULT_FAILED
        self.set_mode(custom_mode)
        return mavlink.MAV_RESULT_ACCEPTED

    def set_mode(self, mode: int) -> None:
        """Enter MANUAL or FBWA (ValueError for any other number)."""
        if mode not in FLOWN_MODES:
            raise ValueError(f"mode {mode} is not flown by the fake vehicle (MANUAL=0, FBWA=5)")
        if mode != self.mode:
            self.mode = mode
            self._on_mode_change()
            self._statustext(mavlink.MAV_SEVERITY_INFO, PLANE_MODES[mode])
