"""Is the vehicle obeying our overrides? RC_CHANNELS must show them and SERVO_OUTPUT_RAW follow.

The rule, for an override sent at vehicle time t, on every channel we commanded:
- *taken*: an RC_CHANNELS that came after it, at a vehicle time in [t, t + ``WINDOW_S``],
  reports exactly our PWM (ArduPilot reports RC input after overrides, so a rejected override,
  e.g. SYSID_MYGCS not ours, or another source's, shows as other values);
- *driven*: a SERVO_OUTPUT_RAW that came after it, in the same window, reports the value we
  sent (normalized through the vehicle's own RC and SERVO ranges, within ``TOLERANCE``: two
  PWM quantizations).
Once engaged for ``WINDOW_S``, some override must have been taken and some driven within the
last ``WINDOW_S``, else the loop hands back and names the likely causes. Both are needed: the
autopilot's own stabilizer holding trim drives the servos much as our trim commands would.
"""

from __future__ import annotations

from collections import deque

from .actuators import ChannelMap

WINDOW_S = 0.5
TOLERANCE = 0.01  # normalized, about 2 PWM steps on a 1100..1900 channel


class OverrideMonitor:
    """Overrides sent (vehicle time, PWM) against what the autopilot reports."""

    def __init__(self, channels: ChannelMap) -> None:
        self.channels = channels
        self._sent: deque[tuple[float, list[int], dict[str, float]]] = deque()
        self._since: float | None = None
        self.taken_at: float | None = None
        self.driven_at: float | None = None

    @property
    def followed(self) -> bool:
        """An override of this engagement was both taken and driven."""
        return self.taken_at is not None and self.driven_at is not None

    def start(self, t: float) -> None:
        """Engaged at vehicle time ``t``."""
        self._sent.clear()
        self._since, self.taken_at, self.driven_at = t, None, None

    def sent(self, t: float, pwm: list[int]) -> None:
        """An override went out at vehicle time ``t`` with these channel PWMs."""
        values = {}
        for surface, ch in self.channels.rc_channel.items():
            p = pwm[ch - 1]
            if 0 < p < 65535:
                r = self.channels.rc_range[surface]
                values[surface] = r.pwm_to_range(p) if surface == "throttle" \
                    else r.pwm_to_angle(p)
        self._sent.append((t, list(pwm), values))
        while self._sent and self._sent[0][0] < t - 2 * WINDOW_S:
            self._sent.popleft()

    def _recent(self, t: float):
        return ((pwm, values) for t_sent, pwm, values in self._sent
                if t_sent <= t <= t_sent + WINDOW_S and values)

    def rc_channels(self, t: float, rc_pwm: list[int]) -> None:
        """An RC_CHANNELS at vehicle time ``t``."""
        for pwm, _ in self._recent(t):
            if all(rc_pwm[i] == p for i, p in enumerate(pwm[:8]) if 0 < p < 65535):
                self.taken_at = t
                return

    def servo(self, t: float, servo_pwm: list[int]) -> None:
        """A SERVO_OUTPUT_RAW at vehicle time ``t``."""
        applied = self.channels.applied(servo_pwm)
        for _, values in self._recent(t):
            if all(abs(applied[s] - v) <= TOLERANCE for s, v in values.items()):
                self.driven_at = t
                return

    def failure(self, t: float) -> str | None:
        """The reason to hand back at vehicle time ``t``, or None."""
        if self._since is None or t - self._since < WINDOW_S:
            return None
        taken = self.taken_at if self.taken_at is not None else self._since
        driven = self.driven_at if self.driven_at is not None else self._since
        if t - taken > WINDOW_S:
            return (f"vehicle not taking our overrides for {t - taken:.2f} s (SYSID_MYGCS not "
                    "our sysid? another override source?)")
        if t - driven > WINDOW_S:
            return (f"servos not following our overrides for {t - driven:.2f} s (RC failsafe? "
                    "servo functions not as read at connect?)")
        return None
