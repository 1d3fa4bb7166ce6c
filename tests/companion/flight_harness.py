"""Closed loops for the attack tests: a real ``plant-bridge`` process (JSBSim c172p) and a real
``companion`` process over loopback UDP, optionally through a ``Relay`` (a router in this
process, as mavlink-router or MAVProxy would sit) that can drop frames or inject an
attacker's, all from the vehicle's address. Judged on the plant's truth log."""

from __future__ import annotations

import csv
import json
import math
import os
import re
import select
import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from conftest import free_udp_port  # noqa: E402  (tests/ is on the path)
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

WINGS_LEVEL = """
name = "wings_level"
duration_s = {duration}
[aircraft]
name = "c172p"
airspeed_mps = 50.0
altitude_m = 1000.0
heading_deg = 0.0
[controller]
file = "c172p.toml"
law = "ir_mrac"
longitudinal = true
[[command]]
t_s = 0.0
bank_deg = 0.0
sideslip_deg = 0.0
airspeed_mps = 50.0
altitude_m = 1000.0
"""


def vehicle_mav() -> mavlink.MAVLink:
    """An encoder claiming to be the vehicle (sysid 1, compid 1)."""
    return mavlink.MAVLink(None, srcSystem=1, srcComponent=1)


class Relay:
    """Forwards datagrams between the bridge and the companion. ``hook(msg)`` is called with
    every parsed message from the vehicle and returns (forward?, [datagrams to send to the
    companion after it])."""

    def __init__(self, companion_port: int,
                 hook: Callable[[object], tuple[bool, list[bytes]]] | None = None) -> None:
        self.companion = ("127.0.0.1", companion_port)
        self.vehicle_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.vehicle_side.bind(("127.0.0.1", 0))
        self.port = self.vehicle_side.getsockname()[1]
        self.companion_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.companion_side.bind(("127.0.0.1", 0))
        self.hook = hook
        self.vehicle_addr: tuple | None = None
        self.from_companion: list[object] = []
        self._stop = False
        self._parse_v = mavlink.MAVLink(None)
        self._parse_v.robust_parsing = True
        self._parse_c = mavlink.MAVLink(None)
        self._parse_c.robust_parsing = True
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def inject(self, data: bytes) -> None:
        """One datagram to the companion from the vehicle's address."""
        self.companion_side.sendto(data, self.companion)

    def to_vehicle(self, data: bytes) -> None:
        if self.vehicle_addr is not None:
            self.vehicle_side.sendto(data, self.vehicle_addr)

    def _run(self) -> None:
        socks = [self.vehicle_side, self.companion_side]
        while not self._stop:
            ready, _, _ = select.select(socks, [], [], 0.05)
            for s in ready:
                try:
                    data, addr = s.recvfrom(65535)
                except OSError:
                    continue
                if s is self.vehicle_side:
                    self.vehicle_addr = addr
                    self._from_vehicle(data)
                else:
                    self.from_companion.extend(self._parse_c.parse_buffer(data) or [])
                    self.to_vehicle(data)

    def _from_vehicle(self, data: bytes) -> None:
        """A datagram may hold several messages (an impaired link's burst): the hook judges
        each, and what it keeps or adds goes on as one datagram, in order."""
        msgs = self._parse_v.parse_buffer(data) or []
        if self.hook is None:
            self.companion_side.sendto(data, self.companion)
            return
        out = []
        for msg in msgs:
            forward, extra = self.hook(msg)
            if forward:
                out.append(bytes(msg.get_msgbuf()))
            out += extra
        if out:
            self.companion_side.sendto(b"".join(out), self.companion)

    def close(self) -> None:
        self._stop = True
        self._thread.join(2)
        self.vehicle_side.close()
        self.companion_side.close()


@dataclass
class Flight:
    truth: list[dict[str, float]]
    text: str  # the companion's stdout + stderr
    returncode: int
    bridge_text: str
    counters: dict = field(default_factory=dict)
    relay_messages: list = field(default_factory=list)  # what the companion sent the vehicle

    def max_bank_deg(self, after_s: float = 0.0) -> float:
        return max(abs(math.degrees(r["roll_rad"])) for r in self.truth if r["t_s"] >= after_s)

    def event_times(self, needle: str) -> list[float]:
        """Vehicle times of the companion's lines containing ``needle``."""
        return [float(m.group(1)) for m in re.finditer(r"\[\s*([\d.]+) s\] companion: (.*)",
                                                       self.text) if needle in m.group(2)]


def fly(tmp_path: Path, *, duration_s: float = 6.0, clock: str = "lockstep",
        companion_args: list[str] | None = None, bridge_args: list[str] | None = None,
        hook=None, during: Callable[[Relay | None, subprocess.Popen], None] | None = None,
        before: Callable[[Relay | None], None] | None = None,
        relay: bool = True, scenario: str | None = None, timeout_s: float = 120.0) -> Flight:
    """One flight; ``before(relay)`` runs once the companion started, before the vehicle
    does; ``during(relay, companion)`` while it flies (e.g. an attack)."""
    port = free_udp_port()
    scn = tmp_path / "scenario.toml"
    scn.write_text(scenario or WINGS_LEVEL.format(duration=duration_s))
    r = Relay(port, hook) if relay else None
    truth = tmp_path / "truth.csv"
    clock_args = ["--clock", clock] + (["--lockstep-timeout-s", "0.5"] if clock == "lockstep"
                                       else [])
    companion = subprocess.Popen(
        [sys.executable, "-m", "companion.cli", "--connect", f"udpin:127.0.0.1:{port}",
         "--controller", "c172p", "--schedule", str(scn), "--tlog", str(tmp_path / "c.tlog"),
         "--duration-s", str(duration_s - 0.1), *(companion_args or [])],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if before is not None:
        before(r)
    bridge = subprocess.Popen(
        [sys.executable, "-m", "plant_bridge.cli", "--out",
         f"udpout:127.0.0.1:{r.port if r else port}", "--aircraft", "c172p", "--scenario",
         str(scn), "--truth-log", str(truth), "--duration-s", str(duration_s), "--armed",
         "--mode", "MANUAL", "--wait-for-companion-s", "15", *clock_args,
         *(bridge_args or [])],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        if during is not None:
            during(r, companion)
        _, bridge_err = bridge.communicate(timeout=timeout_s)
        try:
            text, _ = companion.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            companion.send_signal(signal.SIGINT)
            text, _ = companion.communicate(timeout=10)
    finally:
        for p in (companion, bridge):
            if p.poll() is None:
                p.kill()
                p.communicate()
        if r is not None:
            r.close()
    with truth.open() as f:
        rows = [{k: float(v) for k, v in row.items() if _is_number(v)} for row in
                csv.DictReader(f)]
    m = re.search(r"counters (\{.*\})", bridge_err)
    return Flight(rows, text, companion.returncode, bridge_err,
                  json.loads(m.group(1)) if m else {}, list(r.from_companion) if r else [])


def _is_number(v: str) -> bool:
    try:
        float(v)
    except (TypeError, ValueError):
        return False
    return True
