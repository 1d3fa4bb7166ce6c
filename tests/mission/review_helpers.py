"""Helpers for the ``mission review`` tests: the CLI entry point, headless Chromium, and a
DataFlash writer following the format pymavlink's DFReader documents and parses."""

from __future__ import annotations

import argparse
import os
import struct
import subprocess
from pathlib import Path

import pytest

from mission import cli as mission_cli
from mission.review.cli import add_review_parser

CHROMIUM = "/usr/bin/chromium"


def mission_main(argv: list[str]) -> int:
    """``mission`` as a user runs it; adds ``review`` if the lead has not wired it in yet."""
    parser = mission_cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    if "review" in sub.choices:
        return mission_cli.main(argv)
    original = mission_cli.build_parser

    def with_review() -> argparse.ArgumentParser:
        p = original()
        add_review_parser(next(a for a in p._actions
                               if isinstance(a, argparse._SubParsersAction)))
        return p

    mission_cli.build_parser = with_review
    try:
        return mission_cli.main(argv)
    finally:
        mission_cli.build_parser = original


def need_chromium() -> str:
    """Chromium's path; skipped (with the reason) only outside CI."""
    if os.path.exists(CHROMIUM):
        return CHROMIUM
    if os.environ.get("CI"):
        pytest.fail(f"{CHROMIUM} missing in CI: scripts/install-chromium.sh should install it")
    pytest.skip(f"{CHROMIUM} not installed (scripts/install-chromium.sh installs it)")


def chromium(page: Path, profile: Path, *, screenshot: Path | None = None,
             width: int = 1366, height: int = 3000) -> str:
    """Load a page in headless Chromium: the DOM after load, or a screenshot."""
    args = [need_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
            "--no-first-run", "--disable-background-networking", "--disable-component-update",
            "--disable-sync", f"--user-data-dir={profile}", f"--window-size={width},{height}"]
    args += [f"--screenshot={screenshot}"] if screenshot else ["--dump-dom"]
    proc = subprocess.run(args + [page.as_uri()], capture_output=True, text=True, timeout=90)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


# --- DataFlash ---------------------------------------------------------------------------

_STRUCT = {"Q": "Q", "f": "f", "c": "h", "C": "H", "B": "B", "M": "b", "H": "H", "h": "h",
           "I": "I", "i": "i", "Z": "64s", "N": "16s", "n": "4s", "L": "i"}
_SCALE = {"c": 100.0, "C": 100.0, "L": 1e7}


class DataFlashWriter:
    """Writes an ArduPilot DataFlash .bin: each record is 0xA3 0x95, a type byte and the fields
    packed little-endian as its FMT record declares; FMT (type 128, 89 bytes: Type, Length,
    Name[4], Format[16], Columns[64]) declares every other type before its first use. 'c'/'C'
    fields hold centi-units (int16/uint16 x 100), as ArduPilot writes degrees."""

    def __init__(self) -> None:
        self.data = bytearray()
        self.formats: dict[str, tuple[int, str, list[str]]] = {}

    def fmt(self, name: str, fmt: str, columns: str) -> None:
        mtype = 129 + len(self.formats)
        length = 3 + struct.calcsize("<" + "".join(_STRUCT[c] for c in fmt))
        self.formats[name] = (mtype, fmt, columns.split(","))
        self.data += b"\xa3\x95\x80" + struct.pack("<BB4s16s64s", mtype, length, name.encode(),
                                                   fmt.encode(), columns.encode())

    def write(self, name: str, **values) -> None:
        mtype, fmt, columns = self.formats[name]
        packed = []
        for c, col in zip(fmt, columns, strict=True):
            v = values[col]
            if c in "ZNn":
                packed.append(str(v).encode())
            elif c in _SCALE:
                packed.append(int(round(v * _SCALE[c])))
            elif c in "fd":
                packed.append(float(v))
            else:
                packed.append(int(v))
        self.data += bytes([0xA3, 0x95, mtype]) + struct.pack(
            "<" + "".join(_STRUCT[c] for c in fmt), *packed)

    def save(self, path: Path) -> Path:
        path.write_bytes(bytes(self.data))
        return path
