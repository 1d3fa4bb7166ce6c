"""When the companion may fly the aircraft: engage and disengage decisions, each with a reason.

Engage only when the vehicle is armed, in the configured mode, every required telemetry source
is fresh, the aircraft is inside the envelope and (if configured) the pilot's switch channel is
high. Disengage (the loop then releases every channel) on stale telemetry, an envelope
exceedance, a non-finite number anywhere in the loop, the pilot's switch, a mode change,
disarming, or a stop request (SIGINT/SIGTERM). After a disengagement the companion re-engages
by itself only if ``auto_reengage`` is set, once every condition has held for
``reengage_after_s``; by default the pilot re-engages by toggling the switch or the mode. Never
after a stop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .telemetry import VehicleState

REQUIRED_SOURCES = ("ATTITUDE", "VFR_HUD", "AOA_SSA", "SERVO_OUTPUT_RAW")


@dataclass(frozen=True)
class SafetyLimits:
    """Engage conditions and envelope; angles in radians, speeds in m/s, heights in m."""

    # ArduPlane MANUAL: only there do RC overrides drive the surfaces directly (in FBWA they
    # are attitude demands to the autopilot's own stabilizer)
    engage_mode: int = 0
    stale_s: float = 0.3
    max_bank_rad: float = math.radians(60.0)
    min_airspeed_mps: float = 15.0
    max_airspeed_mps: float = 90.0
    min_alt_rel_m: float = 50.0
    switch_channel: int = 0  # 0: no pilot switch; else engage needs PWM >= switch_pwm
    switch_pwm: int = 1700
    auto_reengage: bool = False
    reengage_after_s: float = 2.0

    def __post_init__(self) -> None:
        for name in ("stale_s", "max_bank_rad", "min_airspeed_mps", "max_airspeed_mps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"safety limit {name} must be positive and finite, got {value}")
        if self.max_airspeed_mps <= self.min_airspeed_mps:
            raise ValueError("safety limit max_airspeed_mps must exceed min_airspeed_mps")
        if not 0 <= self.switch_channel <= 18:
            raise ValueError(f"switch_channel must be 0..18, got {self.switch_channel}")


class Supervisor:
    """Tracks the engaged flag and says why it changed."""

    def __init__(self, limits: SafetyLimits, required: tuple[str, ...] = REQUIRED_SOURCES):
        self.limits = limits
        self.required = required
        self.engaged = False
        self.stopped = False
        self._ok_since: float | None = None
        self._ever_engaged = False
        self._needs_rearm = False  # after a disengage: wait for a switch/mode toggle

    def blockers(self, state: VehicleState, now: float,
                 answered_at: float = -math.inf) -> list[str]:
        """Every reason the companion may not fly now (empty: it may). ``answered_at``: when
        our last override went out; a source is stale when nothing new came for ``stale_s``
        since its last message *and* since that answer, so that our own frame's computing time
        is not counted against the vehicle (a vehicle in lockstep waits for the answer)."""
        lim = self.limits
        reasons = []
        if self.stopped:
            reasons.append("stop requested")
        if not state.armed:
            reasons.append("vehicle disarmed")
        if state.custom_mode != lim.engage_mode:
            reasons.append(f"mode {state.custom_mode} is not {lim.engage_mode}")
        for source in self.required:
            if min(state.age(source, now), now - answered_at) > lim.stale_s:
                reasons.append(f"{source} stale")
        if abs(state.roll) > lim.max_bank_rad:
            reasons.append(f"bank {math.degrees(state.roll):.0f} deg beyond limit")
        if not lim.min_airspeed_mps <= state.airspeed <= lim.max_airspeed_mps:
            reasons.append(f"airspeed {state.airspeed:.1f} m/s outside envelope")
        if state.alt_rel < lim.min_alt_rel_m and "GLOBAL_POSITION_INT" in state.received:
            reasons.append(f"altitude {state.alt_rel:.0f} m below floor")
        if lim.switch_channel and state.rc_pwm[lim.switch_channel - 1] < lim.switch_pwm:
            reasons.append("pilot switch off")
        return reasons

    def update(self, state: VehicleState, now: float, finite: bool = True,
               answered_at: float = -math.inf) -> str | None:
        """Re-evaluate; returns 'ENGAGED' or 'DISENGAGED: reason' when the flag changes."""
        reasons = self.blockers(state, now, answered_at)
        if not finite:
            reasons.insert(0, "non-finite or out-of-range number in the loop")
        if self.engaged:
            if reasons:
                self.engaged = False
                self._needs_rearm = True
                self._ok_since = None
                return "DISENGAGED: " + reasons[0]
            return None
        if reasons:
            self._ok_since = None
            # a mode/switch toggle or disarm re-arms the engage logic after a disengagement
            if any(r.startswith(("mode", "pilot switch", "vehicle disarmed")) for r in reasons):
                self._needs_rearm = False
            return None
        if self._ok_since is None:
            self._ok_since = now
        if self._needs_rearm and (not self.limits.auto_reengage
                                  or now - self._ok_since < self.limits.reengage_after_s):
            return None
        self.engaged = True
        self._needs_rearm = False
        return "ENGAGED"

    def stop(self) -> str | None:
        """A stop request (signal): disengage for good."""
        self.stopped = True
        if self.engaged:
            self.engaged = False
            return "DISENGAGED: stop requested"
        return None
