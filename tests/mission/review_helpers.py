"""Helpers for the ``mission review`` tests: the CLI entry point, headless Chromium, and a
DataFlash writer following the format pymavlink's DFReader documents and parses."""

from __future__ import annotations

import argparse
import os
import struct
from contextlib import contextmanager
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


# --- a real browser ------------------------------------------------------------------------

BROWSER_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run"]


@contextmanager
def browser_page(page: Path, width: int = 1366, height: int = 900):
    """The report opened in the installed Chromium driven by playwright (no browser
    download): (page, console errors and page errors, requested URLs)."""
    playwright = pytest.importorskip("playwright.sync_api", reason="playwright not installed "
                                     "(pip install -e '.[test]')")
    errors: list[str] = []
    requests: list[str] = []
    with playwright.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=need_chromium(), args=BROWSER_ARGS)
        try:
            tab = browser.new_page(viewport={"width": width, "height": height})
            tab.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            tab.on("pageerror", lambda e: errors.append(str(e)))
            tab.on("request", lambda r: requests.append(r.url))
            tab.goto(page.as_uri(), wait_until="load")
            tab.wait_for_function("document.querySelectorAll('div.plot .main-svg').length > 0")
            yield tab, errors, requests
        finally:
            browser.close()


def real_log(name: str) -> Path:
    """A real log of ../shared/reallogs (beside the clone in CI; beside the worktrees here),
    skipped with the reason when absent: real data, never copied into the project."""
    root = Path(__file__).resolve().parents[2]
    for shared in (root.parent / "shared", root.parent.parent / "shared"):
        if (shared / "reallogs" / name).is_file():
            return shared / "reallogs" / name
    pytest.skip(f"../shared/reallogs/{name} absent (real flight data kept beside the clone)")


# --- PX4 ULog ----------------------------------------------------------------------------

_ULOG_TYPES = {"uint64_t": "Q", "float": "f", "double": "d", "uint8_t": "B", "int32_t": "i",
               "bool": "?"}


class ULogWriter:
    """Writes a PX4 ULog as its specification (docs.px4.io, "ULog File Format") lays it out: a
    16-byte header ("ULog" 01 12 35, version 1, start time in us), then messages of
    (uint16 size, uint8 type, payload): formats 'F' ("name:type field;..."), info 'I', parameters
    'P' and their defaults 'Q', subscriptions 'A', data 'D' and log texts 'L'."""

    def __init__(self) -> None:
        self.data = bytearray(b"ULog\x01\x12\x35\x01" + struct.pack("<Q", 0))
        self.formats: dict[str, list[tuple[str, str]]] = {}
        self.ids: dict[str, int] = {}

    def _msg(self, kind: str, payload: bytes) -> None:
        self.data += struct.pack("<HB", len(payload), ord(kind)) + payload

    def fmt(self, name: str, fields: str) -> None:
        """``fields``: "uint64_t timestamp;float[4] q;..." (timestamp first)."""
        self.formats[name] = [tuple(f.split()) for f in fields.strip(";").split(";")]
        self._msg("F", f"{name}:{fields}".encode())

    def info(self, key: str, value: str) -> None:
        k = f"char[{len(value)}] {key}".encode()
        self._msg("I", bytes([len(k)]) + k + value.encode())

    def param(self, name: str, value: float, default: float | None = None) -> None:
        k = f"float {name}".encode()
        self._msg("P", bytes([len(k)]) + k + struct.pack("<f", value))
        if default is not None:  # bit 0: the system default
            self._msg("Q", bytes([1, len(k)]) + k + struct.pack("<f", default))

    def subscribe(self, name: str) -> None:
        self.ids[name] = len(self.ids)
        self._msg("A", struct.pack("<BH", 0, self.ids[name]) + name.encode())

    def write(self, name: str, **values) -> None:
        packed = b""
        for ftype, fname in self.formats[name]:
            base, _, count = ftype.partition("[")
            n = int(count.rstrip("]")) if count else 1
            vals = values[fname] if count else [values[fname]]
            packed += struct.pack("<" + _ULOG_TYPES[base] * n, *vals)
        self._msg("D", struct.pack("<H", self.ids[name]) + packed)

    def text(self, t_us: int, message: str, level: int = 6) -> None:
        self._msg("L", struct.pack("<BQ", ord("0") + level, t_us) + message.encode())

    def save(self, path: Path) -> Path:
        path.write_bytes(bytes(self.data))
        return path


# --- scripted tlogs ----------------------------------------------------------------------

class TlogScript:
    """A vehicle (1/1) and a companion (255/191) writing MAVLink 2 frames into one tlog
    (``companion.tlog.TlogWriter``) on a running wall-clock stamp."""

    def __init__(self, path: Path) -> None:
        from pymavlink.dialects.v20 import ardupilotmega as mavlink

        from companion.tlog import TlogWriter

        self.vehicle, self.comp = mavlink.MAVLink(None, 1, 1), mavlink.MAVLink(None, 255, 191)
        self.log = TlogWriter(path)
        self.stamp = 1.7e9

    def send(self, mav, msg, dt: float = 1e-4) -> None:
        self.stamp += dt
        self.log.write(msg.pack(mav), self.stamp)

    def close(self) -> None:
        self.log.close()
