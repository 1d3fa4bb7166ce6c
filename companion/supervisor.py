"""When the companion may fly the aircraft: engage and disengage decisions, each with a reason.

Engage only on a pilot's act after the companion is running (a transition into the engage mode,
or the switch channel going high; ``engage_now`` waives it for the first engagement, for CI and
scripted flights), when the vehicle is armed, in the configured mode, every required stream is
fresh, the aircraft is inside the envelope and (if configured) the pilot's switch is high.

Freshness: the clock stream (ATTITUDE) is stale when nothing came for ``stale_s`` on the
companion's clock (and since our last answer, so that our own computing time is not counted
against a lockstep vehicle, which waits for it); every other required stream is stale when it
is ``stale_s`` older than the newest ATTITUDE on the vehicle's clock, by itself. With
``lockstep`` (a simulator whose clock waits for our answers: it flies nothing while it sends
nothing, and on a loaded machine it may be starved of the CPU for longer than ``stale_s``)
the clock stream's limit on the companion's clock is ``LOCKSTEP_SILENCE_S`` instead: a vehicle
that went away is still noticed, a slow one is not taken for a dead link.

Disengage (the loop then releases every channel) on stale telemetry, an envelope exceedance, a
non-finite number anywhere in the loop, a control surface held at a limit of its range for
more than ``max_saturated_fraction`` of the last ``saturation_window_s`` of engaged flight
(``SaturationWatch``: a limit cycle no envelope check sees), the pilot's switch, a mode
change, disarming, or a stop request (SIGINT/SIGTERM); the loop adds its own reasons
(implausible samples, a vehicle not obeying, a restart, a stall). After a disengagement the
companion re-engages by itself only if ``auto_reengage`` is set, once every condition has held
for ``reengage_after_s``; otherwise the pilot re-engages by a new act. Never after a stop.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

from .config import FieldError
from .telemetry import VehicleState

REQUIRED_SOURCES = ("ATTITUDE", "VFR_HUD", "AOA_SSA", "SERVO_OUTPUT_RAW")
CLOCK_SOURCE = "ATTITUDE"
LOCKSTEP_SILENCE_S = 10.0
MANUAL = 0
ON_MARGIN = ("refuse", "nominal")  # beyond a law's delay margin (companion.margin_gate)
DELAY_PRIOR = ("band", "nominal", "file")  # until the delay is measured (companion.margin_gate)
# ranges of each [safety] value: (minimum, maximum, what it is)
RANGES = {
    "stale_s": (0.02, 1.0, "seconds (one frame to 1 s: overrides must not outlive the data)"),
    "max_bank_rad": (0.05, math.radians(90.0), "radians, at most pi/2 (90 deg)"),
    "min_airspeed_mps": (1.0, 700.0, "m/s"),
    "max_airspeed_mps": (1.0, 700.0, "m/s"),
    "min_alt_rel_m": (0.0, 10000.0, "m above home"),
    "switch_channel": (0, 18, "an RC channel, 0 for none"),
    "switch_pwm": (800, 2200, "PWM"),
    "reengage_after_s": (0.0, 60.0, "seconds"),
    "saturation_window_s": (0.5, 10.0, "seconds of engaged flight"),
    "max_saturated_fraction": (0.2, 1.0, "of the window (1: never hand back)"),
}
WATCHED_SURFACES = ("aileron", "elevator", "rudder")
LIMIT_TOLERANCE = 1e-6  # normalized command units: commands are clipped exactly to a limit


@dataclass(frozen=True)
class SafetyLimits:
    """Engage conditions and envelope; angles in radians, speeds in m/s, heights in m."""

    # ArduPlane MANUAL, the only accepted value: only there do RC overrides drive the surfaces
    # directly (in FBWA they are attitude demands to the autopilot's own stabilizer)
    engage_mode: int = MANUAL
    stale_s: float = 0.3
    max_bank_rad: float = math.radians(60.0)
    min_airspeed_mps: float = 15.0
    max_airspeed_mps: float = 90.0
    min_alt_rel_m: float = 50.0
    switch_channel: int = 0  # 0: no pilot switch; else engage needs PWM >= switch_pwm
    switch_pwm: int = 1700
    auto_reengage: bool = False
    reengage_after_s: float = 2.0
    on_margin: str = "nominal"
    delay_prior: str = "band"
    # measured (lockstep, 240 s): the default flight's largest 2 s window at a limit is ~18 %
    # (CG-MRAC's aileron); the delay-driven elevator limit cycles 70-97 %
    saturation_window_s: float = 2.0
    max_saturated_fraction: float = 0.5

    def __post_init__(self) -> None:
        """Every value in its stated range (``RANGES``): FieldError names the key."""
        if self.engage_mode != MANUAL:
            raise FieldError("engage_mode", f"{MANUAL} (ArduPlane MANUAL: the only mode where "
                             "overrides are surface commands)", self.engage_mode)
        if self.on_margin not in ON_MARGIN:
            raise FieldError("on_margin", " or ".join(f'"{v}"' for v in ON_MARGIN),
                             self.on_margin)
        if self.delay_prior not in DELAY_PRIOR:
            raise FieldError("delay_prior", " or ".join(f'"{v}"' for v in DELAY_PRIOR),
                             self.delay_prior)
        for name, (lo, hi, what) in RANGES.items():
            value = getattr(self, name)
            if not (math.isfinite(value) and lo <= value <= hi):
                raise FieldError(name, f"{lo:g}..{hi:g} {what}", value)
        if self.max_airspeed_mps <= self.min_airspeed_mps:
            raise FieldError("max_airspeed_mps", "more than min_airspeed_mps",
                             self.max_airspeed_mps)


def limit_ranges(config: Any, longitudinal: bool) -> dict[str, tuple[float, float]]:
    """The range each watched surface's command is clipped to: its ``[surfaces]`` limits and,
    for the elevator flown by the energy controller, the model's delta_e limits about trim."""
    ranges = {}
    for name in WATCHED_SURFACES:
        lim = getattr(config.surfaces, name)
        ranges[name] = (lim.minimum, lim.maximum)
    if longitudinal:
        model = config.longitudinal.model
        lo, hi = ranges["elevator"]
        ranges["elevator"] = (max(lo, model.elevator_trim + model.limits.delta_e_min),
                              min(hi, model.elevator_trim + model.limits.delta_e_max))
    return ranges


class SaturationWatch:
    """Per surface, the fraction of the engaged frames of the last ``window_s`` (vehicle time)
    whose command sat at a limit of its range; judged once a whole window has been flown."""

    def __init__(self, ranges: dict[str, tuple[float, float]], window_s: float,
                 max_fraction: float) -> None:
        self.ranges = ranges
        self.window_s = window_s
        self.max_fraction = max_fraction
        self.reset()

    def reset(self) -> None:
        """A new engagement: nothing flown yet."""
        self._frames: deque[tuple[float, tuple[bool, ...]]] = deque()
        self._counts = [0] * len(self.ranges)
        self._start: float | None = None

    def observe(self, t_s: float, surfaces: dict[str, float]) -> None:
        """One engaged frame's commands at vehicle time ``t_s``."""
        tol = LIMIT_TOLERANCE
        flags = tuple(surfaces[name] <= lo + tol or surfaces[name] >= hi - tol
                      for name, (lo, hi) in self.ranges.items())
        if self._start is None:
            self._start = t_s
        self._frames.append((t_s, flags))
        for i, flag in enumerate(flags):
            self._counts[i] += flag
        while self._frames[0][0] <= t_s - self.window_s:
            for i, flag in enumerate(self._frames.popleft()[1]):
                self._counts[i] -= flag

    def failure(self) -> str | None:
        """'elevator at its limit 80%' (of the window) beyond the fraction, else None: short
        enough that 'companion: DISENGAGED: ' and it make one STATUSTEXT (50 bytes)."""
        if self._start is None or self._frames[-1][0] - self._start < self.window_s:
            return None
        n = len(self._frames)
        for name, count in zip(self.ranges, self._counts, strict=True):
            if count > self.max_fraction * n:
                return f"{name} at its limit {100.0 * count / n:.0f}%"
        return None


class Supervisor:
    """Tracks the engaged flag and says why it changed."""

    def __init__(self, limits: SafetyLimits, required: tuple[str, ...] = REQUIRED_SOURCES,
                 engage_now: bool = False, lockstep: bool = False,
                 surface_ranges: dict[str, tuple[float, float]] | None = None) -> None:
        """``surface_ranges``: the watched surfaces' ranges (``limit_ranges``); None: no
        saturation watch."""
        self.limits = limits
        self.saturation = None if surface_ranges is None else SaturationWatch(
            surface_ranges, limits.saturation_window_s, limits.max_saturated_fraction)
        self.lockstep = lockstep
        self.required = required
        self.engaged = False
        self.stopped = False
        self._ok_since: float | None = None
        self._act = engage_now  # a pilot's act (or --engage-now) not yet used by an engagement
        self._auto = False  # auto_reengage may re-engage without an act
        self._last_mode: int | None = None
        self._last_switch: bool | None = None

    def require_act(self) -> None:
        """From now on only a new pilot's act engages (e.g. after a vehicle restart)."""
        self._act = self._auto = False

    def blockers(self, state: VehicleState, now: float,
                 answered_at: float = -math.inf) -> list[str]:
        """Every reason the companion may not fly now (empty: it may), but the pilot's act."""
        lim = self.limits
        reasons = []
        if self.stopped:
            reasons.append("stop requested")
        if not state.armed:
            reasons.append("vehicle disarmed")
        if state.custom_mode != lim.engage_mode:
            reasons.append(f"mode {state.custom_mode} is not {lim.engage_mode}")
        for source in self.required:
            limit = lim.stale_s
            if source == CLOCK_SOURCE:
                age = min(state.age(source, now), now - answered_at)
                limit = LOCKSTEP_SILENCE_S if self.lockstep else limit
            else:
                age = state.vehicle_age(source)
            if age > limit:
                reasons.append(f"{source} stale" if math.isinf(age)
                               else f"{source} stale ({age:.2f} s)")
        if abs(state.roll) > lim.max_bank_rad:
            reasons.append(f"bank {math.degrees(state.roll):.0f} deg beyond limit")
        if not lim.min_airspeed_mps <= state.airspeed <= lim.max_airspeed_mps:
            reasons.append(f"airspeed {state.airspeed:.1f} m/s outside envelope")
        if state.alt_rel < lim.min_alt_rel_m and "GLOBAL_POSITION_INT" in state.received:
            reasons.append(f"altitude {state.alt_rel:.0f} m below floor")
        if lim.switch_channel and not self._switch_on(state):
            reasons.append("pilot switch off")
        return reasons

    def _switch_on(self, state: VehicleState) -> bool:
        return state.rc_pwm[self.limits.switch_channel - 1] >= self.limits.switch_pwm

    def _watch_acts(self, state: VehicleState) -> None:
        """A transition into the engage mode, or of the switch to on, is a pilot's act."""
        mode = state.custom_mode
        if mode >= 0:
            if self._last_mode is not None and self._last_mode != mode \
                    and mode == self.limits.engage_mode:
                self._act = True
            self._last_mode = mode
        if self.limits.switch_channel and "RC_CHANNELS" in state.received:
            on = self._switch_on(state)
            if self._last_switch is False and on:
                self._act = True
            self._last_switch = on

    @property
    def waiting_for_pilot(self) -> bool:
        """True while only the pilot's act is missing (the loop says so once)."""
        return not self.engaged and not self._act and not self._auto

    def update(self, state: VehicleState, now: float, finite: bool = True,
               answered_at: float = -math.inf, extra: str | None = None) -> str | None:
        """Re-evaluate; returns 'ENGAGED' or 'DISENGAGED: reason' when the flag changes.
        ``extra``: a reason of the loop's own to disengage or not engage."""
        self._watch_acts(state)
        reasons = self.blockers(state, now, answered_at)
        if extra:
            reasons.insert(0, extra)
        if not finite:
            reasons.insert(0, "non-finite or out-of-range number in the loop")
        saturated = self.saturation.failure() if self.engaged and self.saturation else None
        if saturated:
            reasons.insert(0, saturated)
        if self.engaged:
            if reasons:
                self.engaged = False
                self._auto = self.limits.auto_reengage
                self._ok_since = None
                return "DISENGAGED: " + reasons[0]
            return None
        if reasons:
            self._ok_since = None
            return None
        if self._ok_since is None:
            self._ok_since = now
        if not self._act and not (self._auto
                                  and now - self._ok_since >= self.limits.reengage_after_s):
            return None
        self.engaged = True
        self._act = self._auto = False
        if self.saturation is not None:
            self.saturation.reset()
        return "ENGAGED"

    def stop(self) -> str | None:
        """A stop request (signal): disengage for good."""
        self.stopped = True
        if self.engaged:
            self.engaged = False
            return "DISENGAGED: stop requested"
        return None
