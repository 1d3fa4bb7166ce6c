"""Is the vehicle obeying our overrides? SERVO_OUTPUT_RAW must follow them.

The rule: an override sent at vehicle time t is *followed* when a SERVO_OUTPUT_RAW that came
after it, at a vehicle time in [t, t + ``WINDOW_S``], reports, on every surface we commanded,
the value we sent (normalized through the vehicle's own RC and SERVO ranges, within
``TOLERANCE``: two PWM quantizations). Once engaged for ``WINDOW_S`` the vehicle must have
followed some override within the last ``WINDOW_S``, else the loop hands back and names the
likely causes.
"""

from __future__ import annotations

from collections import deque

from .actuators import ChannelMap

WINDOW_S = 0.5
TOLERANCE = 0.01  # normalized, about 2 PWM steps on a 1100..1900 channel
CAUSES = ("SYSID_MYGCS not our sysid, RC failsafe, or another override source")


class OverrideMonitor:
    """Overrides sent (vehicle time, normalized values) against what the servos report."""

    def __init__(self, channels: ChannelMap) -> None:
        self.channels = channels
        self._sent: deque[tuple[float, dict[str, float]]] = deque()
        self._since: float | None = None
        self.followed_at: float | None = None

    def start(self, t: float) -> None:
        """Engaged at vehicle time ``t``."""
        self._sent.clear()
        self._since, self.followed_at = t, None

    def sent(self, t: float, pwm: list[int]) -> None:
        """An override went out at vehicle time ``t`` with these channel PWMs."""
        values = {}
        for surface, ch in self.channels.rc_channel.items():
            p = pwm[ch - 1]
            if 0 < p < 65535:
                r = self.channels.rc_range[surface]
                values[surface] = r.pwm_to_range(p) if surface == "throttle" \
                    else r.pwm_to_angle(p)
        self._sent.append((t, values))
        while self._sent and self._sent[0][0] < t - 2 * WINDOW_S:
            self._sent.popleft()

    def servo(self, t: float, servo_pwm: list[int]) -> None:
        """A SERVO_OUTPUT_RAW at vehicle time ``t``."""
        applied = self.channels.applied(servo_pwm)
        for t_sent, values in self._sent:
            if t_sent <= t <= t_sent + WINDOW_S and values and all(
                    abs(applied[s] - v) <= TOLERANCE for s, v in values.items()):
                self.followed_at = t
                return

    def failure(self, t: float) -> str | None:
        """The reason to hand back at vehicle time ``t``, or None."""
        if self._since is None or t - self._since < WINDOW_S:
            return None
        last = self.followed_at if self.followed_at is not None else self._since
        if t - last <= WINDOW_S:
            return None
        return f"vehicle not following overrides for {t - last:.2f} s ({CAUSES}?)"
