"""The companion's estimate of its loop delay (issue 12 item 2), as the loop hands it on."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DelayEstimate:
    """Seconds of the vehicle's clock (the plant's time, which the laws' frames and dynamics
    run on; ``companion.loop_delay`` maps our clock onto it); None until measured.
    ``link_s``: override sent -> the servo command that first reports it (link + autopilot);
    ``actuator_s``: servo command -> surface in force (identified in flight); ``confidence``
    0..1; ``ready``: confident enough to act on.
    ``downlink_s``: the vehicle's frame -> its receipt by us (measured only with the clocks
    aligned by TIMESYNC), the part of the loop's delay before the law runs, in no total here:
    ``total_s`` is issue 12's (override sent -> surface), ``loop_s`` the loop's own
    (measurement -> surface), ``margin_s`` the one the margins and bands are held against."""

    link_s: float | None = None
    actuator_s: float | None = None
    confidence: float = 0.0
    ready: bool = False
    downlink_s: float | None = None

    @property
    def total_s(self) -> float | None:
        """``link_s + actuator_s``, None while either is unknown."""
        if self.link_s is None or self.actuator_s is None:
            return None
        return self.link_s + self.actuator_s

    @property
    def loop_s(self) -> float | None:
        """``downlink_s + total_s``, None while either is unknown."""
        total = self.total_s
        return None if total is None or self.downlink_s is None else self.downlink_s + total

    @property
    def margin_s(self) -> float | None:
        """The delay the margins and delay bands are compared with: ``loop_s`` when the
        downlink is measured (they were measured with the whole loop's delay after the
        command, where a sample's age costs the loop as much as an override's), else
        ``total_s`` (clocks aligned by receipts: its link part carries the downlink)."""
        loop = self.loop_s
        return self.total_s if loop is None else loop
