"""The MAVLink2 signing key file of the fake vehicle (the same rule as the companion's).

A key file holds exactly 32 raw bytes (the key), or 64 hex digits (the key written out), or a
passphrase whose SHA-256 is the key: the stripped UTF-8 text, as MAVProxy's ``signing setup
PASSPHRASE``. An unreadable, empty (or blank) or non-UTF-8 file is an error.
"""

from __future__ import annotations

import hashlib
import os
import string
from pathlib import Path

KEY_BYTES = 32


def load_signing_key(path: str | os.PathLike[str]) -> bytes:
    """The 32-byte signing key in the file at ``path``; ValueError (one line) names what is
    wrong."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise ValueError(f"signing key file {str(p)!r}: {e.strerror}") from None
    if len(data) == KEY_BYTES:
        return data
    try:
        text = data.decode("utf-8").strip()
    except UnicodeDecodeError:
        raise ValueError(f"signing key file {str(p)!r} is neither {KEY_BYTES} bytes nor UTF-8 "
                         "text") from None
    if not text:
        raise ValueError(f"signing key file {str(p)!r} is empty")
    if len(text) == 2 * KEY_BYTES and all(c in string.hexdigits for c in text):
        return bytes.fromhex(text)
    return hashlib.sha256(text.encode("utf-8")).digest()
