"""What the companion says: each text as a STATUSTEXT to the vehicle (and the ground behind it)
and a line on its console, stamped with the vehicle's time, and kept in ``events`` (capped);
repeated notices of one kind at most once a second with their count (``ground.Notices``)."""

from __future__ import annotations

from collections.abc import Callable

from .ground import Notices
from .link import Link, mavlink

MAX_EVENTS = 1000


class Announcer:
    """``announce(text)``; ``notice(kind, text, now)`` for what may repeat."""

    def __init__(self, link: Link, say: Callable[[str], None],
                 vehicle_time: Callable[[], float]) -> None:
        self.link = link
        self.say = say
        self.vehicle_time = vehicle_time
        self.events: list[tuple[float, str]] = []
        self.notices = Notices()

    def announce(self, text: str, severity: int = mavlink.MAV_SEVERITY_NOTICE) -> None:
        if len(self.events) >= MAX_EVENTS:
            del self.events[:len(self.events) // 2]
        t = self.vehicle_time()
        self.events.append((t, text))
        self.link.statustext(f"companion: {text}", severity)
        self.say(f"[{t:8.2f} s] companion: {text}")

    def notice(self, kind: str, text: str, now: float) -> None:
        n = self.notices.due(kind, now)
        if n:
            self.announce(text if n == 1 else f"{text} ({n} since the last notice)",
                          mavlink.MAV_SEVERITY_WARNING)
