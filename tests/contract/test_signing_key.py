"""Contract: the companion and the fake vehicle read a signing key file by the same rule
(exactly 32 raw bytes; 64 hex digits; else the SHA-256 of the stripped UTF-8 passphrase), and
refuse the same files with the same words. Each side keeps its own copy on purpose."""

from __future__ import annotations

import hashlib

import pytest

from companion.link import LinkError
from companion.link import load_signing_key as companion_key
from plant_bridge.signing import load_signing_key as vehicle_key

KEY = bytes(range(100, 132))

FILES = {
    "raw 32 bytes": KEY,
    "raw 32 bytes that look like text": b"0123456789abcdef0123456789abcdef",
    "64 hex digits": KEY.hex().encode(),
    "64 hex digits, upper case, newline": KEY.hex().upper().encode() + b"\n",
    "passphrase": b"correct horse battery staple\n",
    "passphrase of 64 characters, not hex": b"g" * 64,
    "passphrase of 63 hex digits": KEY.hex()[:63].encode(),
    "UTF-8 passphrase": "cl\u00e9 d'\u00e9t\u00e9".encode(),
}
EXPECTED = {
    "raw 32 bytes": KEY,
    "raw 32 bytes that look like text": b"0123456789abcdef0123456789abcdef",
    "64 hex digits": KEY,
    "64 hex digits, upper case, newline": KEY,
    "passphrase": hashlib.sha256(b"correct horse battery staple").digest(),
    "passphrase of 64 characters, not hex": hashlib.sha256(b"g" * 64).digest(),
    "passphrase of 63 hex digits": hashlib.sha256(KEY.hex()[:63].encode()).digest(),
    "UTF-8 passphrase": hashlib.sha256("cl\u00e9 d'\u00e9t\u00e9".encode()).digest(),
}


@pytest.mark.parametrize("form", sorted(FILES))
def test_same_key_on_both_sides(tmp_path, form):
    f = tmp_path / "key"
    f.write_bytes(FILES[form])
    assert companion_key(f) == vehicle_key(f) == EXPECTED[form]


@pytest.mark.parametrize("content, words", [(b"", "is empty"), (b" \n\t\n", "is empty"),
                                            (b"\xff\xfe bad", "neither 32 bytes nor UTF-8")])
def test_same_refusal_on_both_sides(tmp_path, content, words):
    f = tmp_path / "key"
    f.write_bytes(content)
    with pytest.raises(LinkError) as on_companion:
        companion_key(f)
    with pytest.raises(ValueError) as on_vehicle:
        vehicle_key(f)
    assert str(on_companion.value) == str(on_vehicle.value)
    assert words in str(on_vehicle.value)


def test_same_refusal_of_a_missing_file(tmp_path):
    f = tmp_path / "missing"
    with pytest.raises(LinkError) as on_companion:
        companion_key(f)
    with pytest.raises(ValueError) as on_vehicle:
        vehicle_key(f)
    assert str(on_companion.value) == str(on_vehicle.value)
