"""What came in on the fake vehicle's links, and what was refused (for tests and the truth log)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Counters:
    """Counts of datagrams, decoded messages and every kind of refusal."""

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

    def count_bad(self, reason: str) -> None:
        """Count one BAD_DATA message by its parser ``reason``."""
        if "CRC" in reason:
            self.bad_crc += 1
        elif "prefix" in reason:
            self.bad_prefix += 1
        elif "length" in reason:
            self.bad_length += 1
        elif "signature" in reason:
            pass  # counted where the signature was checked
        else:
            self.other_bad += 1
