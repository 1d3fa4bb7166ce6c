"""``mission fly``: a scenario flown by ``plant-bridge`` and ``companion`` as two processes over
UDP on 127.0.0.1, the topology of a real flight (the vehicle sends to the companion's port:
bridge ``--out udpout:127.0.0.1:P``, companion ``--connect udpin:127.0.0.1:P``), or with
``--transport pipe`` both in this process over an in-memory byte pipe carrying the same bytes
(``mission.pipe_flight``: the same results in lockstep).

The same scenario file goes to both: the bridge reads its ``[[fault]]`` table (and gets the
aircraft, initial condition and duration on its command line), the companion its
``[[command]]`` schedule (and the controller file of ``[controller]``). The bridge starts armed
in MANUAL, in lockstep by default (``realtime=True``: real time), with a 2 s lockstep timeout
(so a loaded machine never times a frame out, which would make the flight depend on wall
time) and held at frame 0 until the companion's first override (``--wait-for-companion-s``):
two lockstep runs of one scenario fly the same frames and give the same ``results.json``.
Both processes stop at the scenario's duration of vehicle time.

Output folder (``runs/<scenario>/<law>/`` unless given): ``companion.tlog`` (every message in
and out), ``truth.csv`` (the plant's truth, one row per frame), ``bridge.log`` and
``companion.log`` (the processes' own output), ``results.json`` (only what the flight
determines: deterministic) and ``timing.json`` (wall time, real-time factor, loop latency:
not deterministic).

Metrics (``mission.metrics.flight_metrics``) are computed from the tlog alone (decoded by
pymavlink, ``tlog_messages``), as a review of a real flight would be: vehicle time is
ATTITUDE.time_boot_ms; at each vehicle frame the bank is ATTITUDE.roll, sideslip the AOA_SSA.SSA
and airspeed and altitude the VFR_HUD that follow that ATTITUDE (the same frame);
the reference bank is the companion's ``lat_phi_r`` and the engaged flag its ``engaged``, both
NAMED_VALUE_FLOAT aligned by their time_boot_ms (a frame without them counts as disengaged:
the companion publishes only while engaged). Disengagements are the companion's STATUSTEXT
"companion: DISENGAGED: <reason>" at the vehicle time of the last ATTITUDE before them; the
stop at the end of the scenario is not one.

A bad scenario, a missing controller file, a process that fails or dies: one line
(``FlyError`` / ``ConfigError``), the other process stopped, everything already written kept.
Both process groups are stopped in ``finally``: nothing is left running.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from companion.config import ConfigError

if TYPE_CHECKING:  # the laws, the scenario and its checks import scipy: loaded when flying,
    from .pipe_flight import PipeFlight  # so that ``mission --help`` stays fast
    from .scenario import Scenario

LOCKSTEP_TIMEOUT_S = 2.0
"""Lockstep timeout handed to the bridge: long enough that a loaded machine never times out a
frame the companion is computing (a timeout would make the flight depend on wall time); a
dead companion still costs only 3 timeouts before the bridge runs free."""
WAIT_FOR_COMPANION_S = 60.0
"""How long the bridge holds frame 0 for the companion's first override."""
STOP_GRACE_S = 10.0
"""Wall seconds a process gets to exit after SIGINT before its group is killed."""
END_GRACE_S = 5.0
"""Wall seconds one process may outlive the other's normal end before it is stopped."""
VEHICLE_SYSID = 1
COMPANION_SYSID = 255
COMPANION_COMPID = 191
RESULT_KEYS = ("bank_rms_before_deg", "bank_rms_after_deg", "sideslip_peak_deg",
               "alt_excursion_m", "airspeed_excursion_mps")
DISENGAGED = "companion: DISENGAGED: "
ENGAGED = "companion: ENGAGED"


class FlyError(RuntimeError):
    """A flight that could not be flown to its end: ``str(err)`` is the one line to show."""


# --------------------------------------------------------------------------- processes
def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 free right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _console(script: str, module: str) -> list[str]:
    """The console script beside this interpreter (the venv's), else ``python -m module``."""
    exe = Path(sys.executable).parent / script
    if exe.is_file() and os.access(exe, os.X_OK):
        return [str(exe)]
    found = shutil.which(script)
    return [found] if found else [sys.executable, "-m", module]


def bridge_args(scn: Scenario, truth_log: Path, realtime: bool, seed: int = 0) -> list[str]:
    """plant-bridge's arguments for the scenario (all but ``--out``): aircraft and initial
    condition from [aircraft], faults from the file, the plant's seed (noise, turbulence),
    armed in MANUAL, held at frame 0 until the companion answers."""
    args = [
        "--aircraft", scn.aircraft,
        "--airspeed-mps", repr(scn.airspeed_mps), "--altitude-m", repr(scn.altitude_m),
        "--heading-deg", repr(scn.heading_deg), "--scenario", str(scn.path),
        "--truth-log", str(truth_log), "--duration-s", repr(scn.duration_s),
        "--armed", "--mode", "MANUAL", "--wait-for-companion-s", repr(WAIT_FOR_COMPANION_S),
        "--seed", str(seed)]
    if realtime:
        return args + ["--clock", "realtime"]
    return args + ["--clock", "lockstep", "--lockstep-timeout-s", repr(LOCKSTEP_TIMEOUT_S)]


def companion_args(scn: Scenario, law: str, tlog: Path) -> list[str]:
    """companion's arguments for the scenario (all but ``--connect``): controller from
    [controller], schedule from the file."""
    args = ["--controller", str(scn.controller_file), "--law", law,
            "--schedule", str(scn.path), "--tlog", str(tlog),
            "--sysid", str(COMPANION_SYSID), "--compid", str(COMPANION_COMPID),
            "--duration-s", repr(scn.duration_s), "--engage-now"]
    return args if scn.longitudinal else args + ["--no-longitudinal"]


def bridge_command(scn: Scenario, port: int, truth_log: Path, realtime: bool,
                   seed: int = 0) -> list[str]:
    """The plant-bridge process, sending to the companion's port."""
    return (_console("plant-bridge", "plant_bridge.cli") + ["--out", f"udpout:127.0.0.1:{port}"]
            + bridge_args(scn, truth_log, realtime, seed))


def companion_command(scn: Scenario, law: str, port: int, tlog: Path) -> list[str]:
    """The companion process, listening on ``port``."""
    return (_console("companion", "companion.cli") + ["--connect", f"udpin:127.0.0.1:{port}"]
            + companion_args(scn, law, tlog))


def _last_line(path: Path, errors_only: bool = False) -> str:
    """The process's last error line (``NAME: error: ...``), else its last line."""
    try:
        lines = [ln.strip() for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    errors = [ln for ln in lines if ": error:" in ln]
    return (errors or ([] if errors_only else lines) or [""])[-1]


def stop_process(proc: subprocess.Popen | None, sig: int = signal.SIGINT,
                 grace_s: float = STOP_GRACE_S) -> int | None:
    """Signal the process's group, wait ``grace_s``, then kill the group; the exit code."""
    if proc is None:
        return None
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass
        try:
            proc.wait(grace_s)
        except subprocess.TimeoutExpired:
            pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # anything left in the group
    except (ProcessLookupError, PermissionError):
        pass
    return proc.wait()


@dataclass
class BaseFlight:
    """What a flight is (scenario, law, output folder, clock, the plant's seed) and where it
    writes: the companion's tlog, the truth log, the two sides' own output."""

    scenario: Scenario
    law: str
    out_dir: Path
    realtime: bool = False
    seed: int = 0
    wall_s: float = 0.0

    @property
    def tlog(self) -> Path:
        return self.out_dir / "companion.tlog"

    @property
    def truth_log(self) -> Path:
        return self.out_dir / "truth.csv"

    @property
    def bridge_log(self) -> Path:
        return self.out_dir / "bridge.log"

    @property
    def companion_log(self) -> Path:
        return self.out_dir / "companion.log"

    def _prepare(self) -> None:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        for stale in (self.tlog, self.truth_log):  # the tlog writer appends
            stale.unlink(missing_ok=True)


@dataclass
class Flight(BaseFlight):
    """The two processes of one flight over UDP (``with Flight(...) as f: f.wait()``)."""

    port: int = field(default_factory=free_udp_port)
    bridge: subprocess.Popen | None = None
    companion: subprocess.Popen | None = None

    def start(self) -> None:
        """Companion first (it binds the port), then the bridge; each in its own group."""
        self._prepare()
        self._t0 = time.monotonic()
        try:
            self.companion = self._spawn(
                companion_command(self.scenario, self.law, self.port, self.tlog),
                self.companion_log)
            self.bridge = self._spawn(
                bridge_command(self.scenario, self.port, self.truth_log, self.realtime,
                               self.seed),
                self.bridge_log)
        except OSError as exc:
            self.stop()
            raise FlyError(f"cannot start the flight's processes: {exc}") from None

    @staticmethod
    def _spawn(cmd: list[str], log: Path) -> subprocess.Popen:
        with log.open("w") as out:
            return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=out,
                                    stderr=subprocess.STDOUT, start_new_session=True,
                                    env={**os.environ, "PYTHONUNBUFFERED": "1"})

    def wait(self, timeout_s: float | None = None) -> None:
        """Until both have ended; FlyError (the other stopped) if either fails or dies."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        try:
            while True:
                b, c = self.bridge.poll(), self.companion.poll()
                if b is not None and b != 0:
                    raise FlyError(self._died("plant-bridge", b, self.bridge_log))
                if c is not None and c != 0:
                    raise FlyError(self._died("companion", c, self.companion_log))
                if b == 0 and c == 0:
                    return
                if b == 0 or c == 0:
                    # one ended at the scenario's end: the other follows within a frame (the
                    # companion stops at the vehicle time of the bridge's last frame); one
                    # that does not is stopped, as the flight is over
                    name, proc, log = (("companion", self.companion, self.companion_log)
                                       if b == 0 else
                                       ("plant-bridge", self.bridge, self.bridge_log))
                    try:
                        proc.wait(END_GRACE_S)
                    except subprocess.TimeoutExpired:
                        stop_process(proc)
                    if proc.returncode != 0:
                        raise FlyError(self._died(name, proc.returncode, log))
                    return
                if deadline is not None and time.monotonic() > deadline:
                    raise FlyError(f"flight {self.scenario.name}/{self.law} did not end within "
                                   f"{timeout_s:.0f} s of wall time")
                time.sleep(0.05)
        finally:
            self.wall_s = time.monotonic() - self._t0

    def _died(self, name: str, code: int, log: Path) -> str:
        how = f"signal {-code}" if code < 0 else f"code {code}"
        line = _last_line(log, errors_only=code < 0)
        return f"{name} exited with {how}" + (f": {line}" if line else f" (see {log})")

    def stop(self) -> None:
        """Stop both (SIGINT, then kill); idempotent."""
        stop_process(self.companion)
        stop_process(self.bridge)

    def __enter__(self) -> Flight:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


# --------------------------------------------------------------------------- the tlog
@dataclass
class FlightRecord:
    """Time series of a flight at the vehicle's frames, and the companion's events."""

    t_s: np.ndarray
    bank_deg: np.ndarray
    bank_ref_deg: np.ndarray
    sideslip_deg: np.ndarray
    airspeed_mps: np.ndarray
    altitude_m: np.ndarray
    engaged: np.ndarray
    events: list[tuple[float, str]]  # (vehicle time, STATUSTEXT of the companion)
    loop_us: np.ndarray
    messages: int  # decoded (the kinds above)


_WANTED_IDS = (30, 74, 11020, 251, 253)
"""ATTITUDE, VFR_HUD, AOA_SSA, NAMED_VALUE_FLOAT, STATUSTEXT: the messages the metrics need."""


def tlog_messages(path: str | Path, wanted: tuple[int, ...] | None = _WANTED_IDS):
    """(unix time s, message) of a .tlog, decoded by pymavlink (CRC checked); only the
    message ids in ``wanted`` are decoded (all if None), the rest are skipped by their length.

    The tlog framing (8-byte big-endian microseconds, then one MAVLink 1 or 2 frame) is walked
    here rather than by ``mavutil.mavlink_connection(tlog)``, which decodes and post-processes
    every frame: 6-7x slower (5.1 s against 0.76 s for a 30 s flight's 49 k messages). A frame
    cut short at the end (a killed writer) ends the log; a frame failing its CRC is skipped."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink.dialects.v20 import ardupilotmega

    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise FlyError(f"{path}: cannot read the tlog ({exc.strerror})") from None
    mav = ardupilotmega.MAVLink(None)
    i, size = 0, len(data)
    while i + 8 + 8 <= size:
        j = i + 8
        magic = data[j]
        if magic == 0xFD:
            length, incompat = data[j + 1], data[j + 2]
            msgid = data[j + 7] | data[j + 8] << 8 | data[j + 9] << 16
            end = j + 12 + length + (13 if incompat & 1 else 0)
        elif magic == 0xFE:
            length, msgid = data[j + 1], data[j + 5]
            end = j + 8 + length
        else:
            raise FlyError(f"{path}: not a tlog (no MAVLink frame at byte {j})")
        if end > size:
            break
        if wanted is None or msgid in wanted:
            t_s = int.from_bytes(data[i:j], "big") / 1e6
            try:
                yield t_s, mav.decode(bytearray(data[j:end]))
            except ardupilotmega.MAVError:
                pass
        i = end


def read_tlog(path: str | Path, vehicle_sysid: int = VEHICLE_SYSID,
              companion_sysid: int = COMPANION_SYSID) -> FlightRecord:
    """The flight as the companion's tlog holds it (see the module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise FlyError(f"{path}: no tlog (the companion wrote nothing)")
    frames: dict[int, list[float]] = {}  # time_boot_ms -> bank, sideslip, airspeed, alt
    named: dict[int, dict[str, float]] = {}
    events: list[tuple[float, str]] = []
    row = [math.nan] * 4
    t_ms = 0
    n = 0
    for _, m in tlog_messages(path):
        n += 1
        kind, src = m.get_type(), m.get_srcSystem()
        if src == vehicle_sysid:
            # ATTITUDE opens a frame; the AOA_SSA and VFR_HUD that follow it belong to it
            if kind == "ATTITUDE":
                t_ms = m.time_boot_ms
                row = [math.degrees(m.roll), *row[1:]]
                frames[t_ms] = row
            elif kind == "AOA_SSA":
                row[1] = m.SSA
            elif kind == "VFR_HUD":
                row[2], row[3] = m.airspeed, m.alt
        elif src == companion_sysid:
            if kind == "NAMED_VALUE_FLOAT":
                named.setdefault(m.time_boot_ms, {})[m.name] = m.value
            elif kind == "STATUSTEXT":
                events.append((t_ms / 1000.0, m.text))
    times = sorted(frames)
    data = np.array([frames[k] for k in times], float).reshape(-1, 4)
    t = np.array(times, float) / 1000.0
    ref = np.array([named.get(k, {}).get("lat_phi_r", math.nan) for k in times])
    engaged = np.array([named.get(k, {}).get("engaged", 0.0) > 0.5 for k in times], bool) \
        & np.isfinite(ref)
    loop = np.array([v["loop_us"] for v in named.values() if "loop_us" in v])
    return FlightRecord(t, data[:, 0], np.degrees(ref), data[:, 1], data[:, 2], data[:, 3],
                        engaged, events, loop, n)


# --------------------------------------------------------------------------- results
def disengagements(events: list[tuple[float, str]], end_s: float) -> list[dict[str, object]]:
    """{t_s, reason} of each DISENGAGED before the scenario's end (the stop at the end, which
    the flight itself asks for, is not a disengagement)."""
    out: list[dict[str, object]] = []
    for t_s, text in events:
        if text.startswith(DISENGAGED):
            reason = text[len(DISENGAGED):]
            if reason == "stop requested" and t_s >= end_s - 1e-9:
                continue
            out.append({"t_s": round(t_s, 3), "reason": reason})
    return out


def _clean(value: float) -> float | None:
    """JSON has no NaN: a metric without samples is null."""
    return None if not math.isfinite(value) else round(float(value), 6)


def flight_results(scn: Scenario, law: str, rec: FlightRecord) -> dict[str, object]:
    """results.json: the metrics of ``mission.metrics`` plus what the flight was."""
    if rec.t_s.size == 0:
        raise FlyError("the tlog holds no vehicle ATTITUDE: the companion never heard the "
                       "vehicle")
    from .metrics import flight_metrics

    metrics = flight_metrics(rec.t_s, rec.bank_deg, rec.bank_ref_deg, rec.sideslip_deg,
                             rec.airspeed_mps, rec.altitude_m, rec.engaged, scn.fault_t_s,
                             scn.airspeed_step, scn.altitude_step)
    engaged_at = [t for t, text in rec.events if text == ENGAGED]
    return {
        "scenario": scn.name,
        "law": law,
        **{k: _clean(metrics[k]) for k in RESULT_KEYS},
        "disengagements": disengagements(rec.events, scn.duration_s),
        "engaged_at_s": [round(t, 3) for t in engaged_at],
        "engaged_fraction": round(float(rec.engaged.mean()), 6),
        "vehicle_time_s": round(float(rec.t_s[-1]), 3),
        "frames": int(rec.t_s.size),
    }


def _timing(flight: Flight | PipeFlight, rec: FlightRecord) -> dict[str, object]:
    loop = np.sort(rec.loop_us)
    sim_s = float(rec.t_s[-1]) if rec.t_s.size else 0.0

    def pct(q: float) -> float | None:
        return round(float(loop[min(loop.size - 1, int(q * loop.size))]), 1) if loop.size \
            else None

    return {"wall_s": round(flight.wall_s, 3), "sim_s": sim_s,
            "real_time_factor": round(sim_s / flight.wall_s, 3) if flight.wall_s else None,
            "clock": "realtime" if flight.realtime else "lockstep",
            "transport": "pipe" if not isinstance(flight, Flight) else "udp",
            "loop_us_median": pct(0.5), "loop_us_p99": pct(0.99),
            "loop_us_max": round(float(loop[-1]), 1) if loop.size else None,
            "tlog_messages": rec.messages}


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.3f}"
    if v is None:
        return "-"
    if isinstance(v, list):
        return str(len(v))
    return str(v)


def summary_table(results: dict[str, dict[str, object]]) -> str:
    """Metrics as rows, one column per flight (keyed by law)."""
    keys = [*RESULT_KEYS, "disengagements", "engaged_fraction"]
    laws = list(results)
    width = max(len(k) for k in keys) + 2
    cols = [max(10, len(law) + 2) for law in laws]
    lines = ["metric".ljust(width) + "".join(law.rjust(c) for law, c in zip(laws, cols,
                                                                              strict=True))]
    for k in keys:
        lines.append(k.ljust(width) + "".join(_fmt(results[law].get(k)).rjust(c)
                                              for law, c in zip(laws, cols, strict=True)))
    return "\n".join(lines)


def _write_json(path: Path, data: object) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    tmp.replace(path)


# --------------------------------------------------------------------------- fly, compare
def default_out_dir(scn: Scenario, law: str) -> Path:
    return Path("runs") / scn.name / law


TRANSPORTS = ("udp", "pipe")
"""How the two sides talk: two processes over UDP on 127.0.0.1 (``Flight``), or one process
over the in-memory byte pipe (``mission.pipe_flight.PipeFlight``): the same bytes either way."""


def fly(scenario_path: str | Path | None = None, law: str | None = None,
        out_dir: Path | None = None, realtime: bool = False, *,
        timeout_s: float | None = None, echo: bool = True, seed: int = 0,
        transport: str = "udp") -> dict[str, object]:
    """Fly one scenario (the shipped default if None) with ``law`` (the scenario's if None) and
    the plant's ``seed`` over ``transport`` (``TRANSPORTS``); returns results.json's content.
    ConfigError for a bad scenario, FlyError for a flight that could not be flown (logs
    kept)."""
    from companion.lateral import LAWS

    from .scenario import load_scenario

    scn = load_scenario(scenario_path)
    law = law or scn.law
    if law not in LAWS:
        raise ConfigError(scn.path, "--law", f"one of {', '.join(LAWS)}", law)
    if transport not in TRANSPORTS:
        raise FlyError(f"transport must be one of {', '.join(TRANSPORTS)}, got {transport!r}")
    out = Path(out_dir) if out_dir is not None else default_out_dir(scn, law)
    if transport == "pipe":
        from .pipe_flight import PipeFlight

        flight: Flight | PipeFlight = PipeFlight(scn, law, out, realtime, seed)
    else:
        flight = Flight(scn, law, out, realtime, seed)
    with flight:
        flight.wait(timeout_s)
    rec = read_tlog(flight.tlog)
    results = flight_results(scn, law, rec)
    _write_json(out / "results.json", results)
    _write_json(out / "timing.json", _timing(flight, rec))
    if echo:
        t = _timing(flight, rec)
        print(f"{scn.name} / {law}: {results['vehicle_time_s']:.1f} s flown in "
              f"{flight.wall_s:.1f} s wall (x{t['real_time_factor']}), {out}")
        print(summary_table({law: results}))
    return results


def compare(scenario_path: str | Path | None, laws: list[str], out_dir: Path | None = None,
            realtime: bool = False, *, echo: bool = True,
            transport: str = "udp") -> dict[str, dict[str, object]]:
    """Fly the scenario once per law into ``out_dir/<law>/``; compare.json keyed by law (the
    flights done so far are written even if a later one fails)."""
    from companion.lateral import LAWS

    from .scenario import load_scenario

    scn = load_scenario(scenario_path)
    bad = [law for law in laws if law not in LAWS]
    if bad or not laws:
        raise ConfigError(scn.path, "--compare", f"a comma list of {', '.join(LAWS)}",
                          ",".join(laws))
    root = Path(out_dir) if out_dir is not None else Path("runs") / scn.name
    root.mkdir(parents=True, exist_ok=True)
    results: dict[str, dict[str, object]] = {}
    try:
        for law in laws:
            results[law] = fly(scn.path, law, root / law, realtime, echo=False,
                               transport=transport)
            if echo:
                print(f"{scn.name} / {law}: done ({root / law})")
    finally:
        if results:
            _write_json(root / "compare.json", results)
    if echo:
        print(summary_table(results))
    return results


# --------------------------------------------------------------------------- command line
def _terminate(signum: int, frame: object) -> None:
    raise SystemExit(128 + signum)  # unwinds through Flight.__exit__: both processes stopped


def _run(args: argparse.Namespace) -> int:
    out = Path(args.out) if args.out else None
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        if args.compare:
            compare(args.scenario, [x.strip() for x in args.compare.split(",") if x.strip()],
                    out, args.realtime, transport=args.transport)
        else:
            fly(args.scenario, args.law, out, args.realtime, transport=args.transport)
    except (ConfigError, FlyError) as exc:
        print(f"mission fly: error: {exc}", file=sys.stderr)
        return 2
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0


def add_fly_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """``mission fly [SCENARIO.toml] [--law L] [--compare a,b,c] [--out DIR] [--realtime]``."""
    p = subparsers.add_parser(
        "fly", help="fly a scenario: plant-bridge and companion over UDP",
        description="Fly a scenario (default: the shipped one) with plant-bridge and companion "
                    "as two processes over UDP on 127.0.0.1; writes the tlog, the truth log "
                    "and results.json to runs/<scenario>/<law>/.")
    p.add_argument("scenario", nargs="?", help="scenario TOML (default: the shipped default)")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--law", metavar="LAW", help="lateral law: nominal, mrac, cmrac, "
                       "ir_mrac or cg_mrac (companion.lateral.LAWS; default: the scenario's)")
    which.add_argument("--compare", metavar="LAWS",
                       help="fly once per law (comma list, e.g. nominal,mrac,ir_mrac) and "
                            "compare")
    p.add_argument("--out", help="output folder (default runs/<scenario>/<law>/ or "
                                 "runs/<scenario>/ with --compare)")
    p.add_argument("--realtime", action="store_true", help="real time instead of lockstep")
    p.add_argument("--transport", choices=TRANSPORTS, default="udp",
                   help="udp: two processes over loopback UDP (default, a real flight's "
                        "topology); pipe: both in this process over an in-memory byte pipe, "
                        "the same bytes")
    p.set_defaults(func=_run)
    return p
