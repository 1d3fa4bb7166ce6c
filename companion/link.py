"""The companion's MAVLink link: the only module of ``companion`` that imports pymavlink.

Connection strings are pymavlink's: ``udpin:0.0.0.0:14550`` (what ArduPilot SITL and MAVProxy's
``--out`` feed), ``udpout:HOST:PORT``, ``tcp:HOST:PORT``, ``tcpin:HOST:PORT``, or a serial
device (``/dev/ttyUSB0`` or ``/dev/ttyACM0,115200``). MAVLink 2, optionally signed.

The companion identifies as an onboard controller (MAV_TYPE_ONBOARD_CONTROLLER) with a
configurable sysid/compid; ArduPilot accepts RC overrides only from sysid == SYSID_MYGCS.
Every frame in and out goes to the tlog (``companion.tlog``).

The link talks to one vehicle (docs/architecture.md, "One frame"): the first HEARTBEAT of an
ArduPilot fixed-wing autopilot (MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_ARDUPILOTMEGA, component 1)
of the expected sysid (``target_system``; 0: any). On ``udpin`` the link then locks onto that
sender's address: everything goes there only, and datagrams from any other address are dropped
unparsed (counted in ``foreign``), so a third party can neither become a destination nor feed
the loop. A ``udpin`` port that another process has bound is refused (pymavlink binds with
SO_REUSEADDR, which on Linux would let a second companion take the traffic silently). With
signing, only a frame whose signature is valid may advance its stream's timestamp (pymavlink
records the timestamp first, so one forged frame would make every genuine one a replay).
"""

from __future__ import annotations

import hashlib
import os
import re
import socket
import struct
import sys
import time
from collections import deque
from collections.abc import Sequence
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")

# the dialect by name: mavutil.mavlink is whatever the last mavlink_connection(dialect=...) in
# this process set (a review of a log in the same process may make it v1.0 "all")
from pymavlink import mavutil  # noqa: E402  (MAVLINK20 must be set first)
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from .arrival_stamp import enable_arrival_stamps, read_datagram  # noqa: E402
from .frame_decoder import FrameDecoder  # noqa: E402
from .frame_encoder import FrameEncoder  # noqa: E402
from .internals_wire import InternalsWire  # noqa: E402
from .tlog import TlogWriter  # noqa: E402

MAV_COMP_ID_ONBOARD_COMPUTER = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER

_NET = re.compile(r"^(udpin|udpout|udp|tcp|tcpin):([^:]+):(\d{1,5})$")
_SERIAL = re.compile(r"^(/dev/[\w./-]+|COM\d+)(,(\d+))?$")
FAST_DECODED = ("ATTITUDE", "VFR_HUD", "AOA_SSA", "GLOBAL_POSITION_INT", "SERVO_OUTPUT_RAW",
                "RC_CHANNELS", "HEARTBEAT")
"""The streams every frame brings, decoded by ``companion.frame_decoder`` when unsigned."""
_NO_EXTENSIONS = (0,) * 10
"""RC_CHANNELS_OVERRIDE's channels 9-18 (extensions): 0, as pymavlink's encoder defaults."""


class LinkError(RuntimeError):
    """A link problem a user can cause or see: bad connection string, no vehicle, dead link."""


def parse_connection(connection: str) -> tuple[str, int | None]:
    """Check a connection string; returns (pymavlink device, baud or None).

    Raises LinkError with the expected forms if the string is not one of them.
    """
    m = _NET.match(connection)
    if m:
        port = int(m.group(3))
        if not 0 < port < 65536:
            raise LinkError(f"bad port {port} in connection string {connection!r}")
        return connection, None
    m = _SERIAL.match(connection)
    if m:
        return m.group(1), int(m.group(3)) if m.group(3) else 57600
    raise LinkError(
        f"bad connection string {connection!r}: expected udpin:HOST:PORT, udpout:HOST:PORT, "
        "tcp:HOST:PORT, tcpin:HOST:PORT or a serial device such as /dev/ttyUSB0,57600")


def _refuse_port_in_use(connection: str) -> None:
    """A udpin port another socket is bound to: one clear error, not a silent share."""
    m = _NET.match(connection)
    if not m or m.group(1) != "udpin":
        return
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.bind((m.group(2), int(m.group(3))))
    except OSError as exc:
        raise LinkError(f"cannot listen on {connection}: {exc.strerror} (another companion or "
                        "ground station on that port?)") from None
    finally:
        probe.close()


def load_signing_key(path: str | Path) -> bytes:
    """The 32-byte MAVLink 2 signing key in the file at ``path`` (the fake vehicle's rule too):
    exactly 32 raw bytes; or 64 hex digits; else the SHA-256 of the stripped UTF-8 text, as
    MAVProxy's ``signing setup PASSPHRASE``. LinkError (one line) for an unreadable, empty or
    non-UTF-8 file."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise LinkError(f"signing key file {str(p)!r}: {exc.strerror}") from None
    if len(data) == 32:
        return data
    try:
        text = data.decode("utf-8").strip()
    except UnicodeDecodeError:
        raise LinkError(f"signing key file {str(p)!r} is neither 32 bytes nor UTF-8 "
                        "text") from None
    if not text:
        raise LinkError(f"signing key file {str(p)!r} is empty")
    if len(text) == 64 and all(c in "0123456789abcdefABCDEF" for c in text):
        return bytes.fromhex(text)
    return hashlib.sha256(text.encode("utf-8")).digest()


def signature_checker(signing, key: bytes):
    """MAVLink 2 signature check in ArduPilot's order: the signature first, and only a valid
    one records the stream's timestamp (a new stream: at most a minute behind). ``signing`` is
    the connection's pymavlink signing state; pymavlink's own check records the timestamp
    first, so one forged frame would make every genuine one a replay."""

    def check_signature(msgbuf: bytearray, src_system: int, src_component: int) -> bool:
        if hashlib.sha256(key + bytes(msgbuf[:-6])).digest()[:6] != bytes(msgbuf[-6:]):
            return False
        tlow, thigh = struct.unpack("<IH", bytes(msgbuf[-12:-6]))
        ts = tlow + (thigh << 32)
        stream = (msgbuf[-13], src_system, src_component)
        last = signing.stream_timestamps.get(stream)
        if (ts <= last) if last is not None else (ts + 6000 * 1000 < signing.timestamp):
            return False
        signing.stream_timestamps[stream] = ts
        signing.timestamp = max(signing.timestamp, ts)
        return True

    return check_signature


def _frame_decoder(mav: mavlink.MAVLink) -> FrameDecoder:
    """The fast decoder of ``FAST_DECODED`` with the classes of the dialect ``mav`` decodes
    with (whatever dialect the connection was opened with)."""
    dialect = sys.modules[type(mav).__module__]
    by_name = {cls.msgname: cls for cls in dialect.mavlink_map.values()}
    return FrameDecoder([by_name[name] for name in FAST_DECODED], dialect.MAVLink_header)


def _override_encoder(mav: mavlink.MAVLink) -> FrameEncoder | None:
    """The fast packer of RC_CHANNELS_OVERRIDE in the dialect ``mav`` packs with, if that is
    MAVLink 2 (else None: pymavlink packs)."""
    dialect = sys.modules[type(mav).__module__]
    if dialect.WIRE_PROTOCOL_VERSION != "2.0":
        return None
    return FrameEncoder(dialect.mavlink_map[dialect.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE])


def _parse_datagram(data: bytes, fast: FrameDecoder | None, mav: mavlink.MAVLink
                    ) -> tuple[list, bool]:
    """The messages of one datagram: the fast decoder's while it can, then pymavlink's parser
    on the rest; and whether a cut frame was left over (dropped: the parser starts afresh)."""
    msgs = []
    i = 0
    while fast is not None and i < len(data):
        decoded = fast.decode(data, i)
        if decoded is None:
            break
        msgs.append(decoded[0])
        i = decoded[1]
    if i == len(data):
        return msgs, False
    msgs += mav.parse_buffer(data[i:] if i else data) or []
    if mav.buf_len() == 0:
        return msgs, False
    mav.buf = bytearray()
    mav.buf_index = 0
    mav.expected_length = mavlink.HEADER_LEN_V1 + 2
    return msgs, True


class Link:
    """One MAVLink connection with tlog, heartbeat and the vehicle it talks to."""

    def __init__(self, connection: str, *, sysid: int = 255,
                 compid: int = MAV_COMP_ID_ONBOARD_COMPUTER,
                 signing_key: bytes | None = None, tlog_path: str | Path | None = None,
                 heartbeat_s: float = 1.0, conn: mavutil.mavfile | None = None,
                 target_system: int = 0) -> None:
        """``conn``: an already open pymavlink connection to use instead of opening
        ``connection`` (then only its label), e.g. an end of ``mission.pipe.pipe_pair``; one
        whose ``datagrams`` attribute is true is parsed datagram by datagram, as UDP is.
        ``target_system``: the vehicle's sysid (0: the first fixed-wing autopilot)."""
        if not 1 <= sysid <= 255 or not 1 <= compid <= 255:
            raise LinkError(f"sysid and compid must be 1..255, got {sysid}/{compid}")
        if not 0 <= target_system <= 255:
            raise LinkError(f"target system must be 0..255, got {target_system}")
        if conn is None:
            device, baud = parse_connection(connection)
            _refuse_port_in_use(connection)
            try:
                conn = mavutil.mavlink_connection(
                    device, baud=baud or 57600, source_system=sysid, source_component=compid,
                    dialect="ardupilotmega", autoreconnect=False)
            except (OSError, ValueError) as exc:
                raise LinkError(f"cannot open {connection!r}: {exc}") from exc
        else:
            conn.mav.srcSystem, conn.mav.srcComponent = sysid, compid
        self.conn = conn
        self.connection = connection
        self.sysid, self.compid = sysid, compid
        if signing_key is not None:
            self.conn.setup_signing(signing_key, sign_outgoing=True)
            self.conn.mav.check_signature = signature_checker(self.conn.mav.signing,
                                                              signing_key)
        self._fast = None if signing_key is not None else _frame_decoder(self.conn.mav)
        self._override = _override_encoder(self.conn.mav)
        self.tlog = TlogWriter(tlog_path) if tlog_path else None
        self.monitor: mavutil.mavfile | None = None
        self._wire = InternalsWire(sysid, compid)
        self.expected_system = target_system
        self.target_system = 0
        self.target_component = 0
        self.vehicle_address: tuple | None = None
        self._server = isinstance(conn, mavutil.mavudp) and conn.udp_server
        # each datagram read carries the kernel's arrival stamp (its messages' ``t_arrival``,
        # monotonic s): on a ``udpin`` socket where the OS gives SO_TIMESTAMPNS
        self.arrival_stamps = self._server and enable_arrival_stamps(conn.port)
        self._pending: deque = deque()
        self._heartbeat_s = heartbeat_s
        self._last_heartbeat = -1e9
        self._datagrams = isinstance(conn, mavutil.mavudp) or getattr(conn, "datagrams", False)
        self.stopped = lambda: False  # a stop request (signal) ends the waits
        # a flying loop writes the tlog itself after each override (``flush_log_if_due``)
        self.log_at_safe_points = False
        self.bad_frames = 0
        self.foreign = 0
        self.received = 0
        self.sent = 0

    # --- sending ------------------------------------------------------------------------

    def send(self, msg) -> None:
        """Encode, send and log one message."""
        try:
            self.conn.mav.send(msg)
        except OSError as exc:
            raise LinkError(f"send on {self.connection} failed: {exc}") from exc
        self.sent += 1
        if self.tlog is not None:
            self.tlog.write(msg.get_msgbuf())

    def _send_frame(self, frame: bytes) -> None:
        """Send and log one frame packed for the connection's next sequence number, as
        pymavlink's ``MAVLink.send`` does with the frame it packs."""
        mav = self.conn.mav
        try:
            mav.file.write(frame)
        except OSError as exc:
            raise LinkError(f"send on {self.connection} failed: {exc}") from exc
        mav.seq = (mav.seq + 1) % 256
        mav.total_packets_sent += 1
        mav.total_bytes_sent += len(frame)
        self.sent += 1
        if self.tlog is not None:
            self.tlog.write(frame)

    def heartbeat_if_due(self, now: float | None = None) -> None:
        now = time.monotonic() if now is None else now
        if now - self._last_heartbeat >= self._heartbeat_s:
            self._last_heartbeat = now
            self.send(self.conn.mav.heartbeat_encode(
                mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                mavlink.MAV_STATE_ACTIVE))

    # --- receiving ----------------------------------------------------------------------

    def poll(self, timeout_s: float = 0.0) -> list:
        """Every message available now, waiting up to ``timeout_s`` for the first one; garbage
        and frames that fail CRC or signing are counted in ``bad_frames`` and dropped."""
        out = list(self._pending)
        self._pending.clear()
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                batch = self._receive()
            except OSError as exc:
                raise LinkError(f"receive on {self.connection} failed: {exc}") from exc
            if not batch:
                if out or time.monotonic() >= deadline:
                    break
                self.conn.select(min(0.005, max(0.0, deadline - time.monotonic())))
                continue
            for msg in batch:
                self._accept(msg, out)
        if not self.log_at_safe_points:
            self.flush_log_if_due()
        return out

    def flush_log_if_due(self) -> None:
        """Write the tlog's held frames to its file if due (``TlogWriter.flush_if_due``)."""
        if self.tlog is not None:
            self.tlog.flush_if_due()

    def newer_frame_waiting(self, t_ms: int) -> bool:
        """Whether an ATTITUDE of the vehicle newer than ``t_ms`` is already waiting on the
        transport (what is read to know is kept, in order, for the next ``poll``)."""
        waiting = self.poll(0.0)
        self._pending.extend(waiting)
        return any(m.get_type() == "ATTITUDE" and self.from_vehicle(m)
                   and m.time_boot_ms > t_ms for m in waiting)

    def _receive(self) -> list:
        """Messages from the transport. On UDP each datagram is parsed on its own and what is
        left of it afterwards (a truncated frame) is dropped: pymavlink's stream parser would
        otherwise complete the fragment with the next datagram's bytes and lose a good frame.
        Unsigned, the per-frame streams (``FAST_DECODED``) are decoded by the fast decoder
        while it can; pymavlink parses what is left."""
        if not self._datagrams:
            msg = self.conn.recv_match(blocking=False)
            return [] if msg is None else [msg]
        address = arrival = None
        if self._server:
            # read the socket ourselves: pymavlink's recv would make every sender a destination
            got = read_datagram(self.conn.port, self.arrival_stamps)
            if got is None:
                return []
            data, address, arrival = got
            if self.vehicle_address is not None and address != self.vehicle_address:
                self.foreign += 1
                return []
        else:
            data = self.conn.recv()
        if not data:
            return []
        msgs, cut = _parse_datagram(data, self._fast, self.conn.mav)
        self.bad_frames += cut
        for msg in msgs:
            msg.src_address = address
            msg.t_arrival = arrival
        return msgs

    def _is_vehicle(self, msg) -> bool:
        return (msg.get_type() == "HEARTBEAT" and msg.type == mavlink.MAV_TYPE_FIXED_WING
                and msg.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
                and msg.get_srcComponent() == mavlink.MAV_COMP_ID_AUTOPILOT1
                and self.expected_system in (0, msg.get_srcSystem()))

    def from_vehicle(self, msg) -> bool:
        """The message is the locked vehicle's (sysid and compid)."""
        return (msg.get_srcSystem(), msg.get_srcComponent()) == (self.target_system,
                                                                 self.target_component)

    def vehicle_text(self) -> str:
        """Which vehicle the link locked onto, for the user."""
        where = "" if self.vehicle_address is None else \
            f" at {self.vehicle_address[0]}:{self.vehicle_address[1]}"
        return f"vehicle sysid {self.target_system} compid {self.target_component}{where}"

    def _accept(self, msg, out: list) -> None:
        if msg.get_type() == "BAD_DATA":
            self.bad_frames += 1
            return
        self.received += 1
        msg.t_rx = time.monotonic()  # receipt time: freshness is judged from it
        if self.tlog is not None:
            self.tlog.write(msg.get_msgbuf())
        if self.target_system == 0:
            if not self._is_vehicle(msg):
                return  # nothing counts before the vehicle is known
            self.target_system = msg.get_srcSystem()
            self.target_component = msg.get_srcComponent()
            address = getattr(msg, "src_address", None)
            if self._server and address is not None:
                self.vehicle_address = address
                self.conn.clients = {address}
        out.append(msg)

    def wait_vehicle(self, timeout_s: float) -> None:
        """Wait for the vehicle's heartbeat (sending ours meanwhile, so udpout peers learn
        us); ``stopped()`` true (a signal) ends the wait with a LinkError."""
        deadline = time.monotonic() + timeout_s
        while self.target_system == 0:
            if self.stopped():
                raise LinkError("stopped while waiting for the vehicle")
            if time.monotonic() > deadline:
                wanted = f"sysid {self.expected_system}" if self.expected_system else \
                    "a fixed-wing ArduPilot autopilot"
                raise LinkError(f"no heartbeat of {wanted} on {self.connection} within "
                                f"{timeout_s:.0f} s")
            self.heartbeat_if_due()
            self._pending.extend(self.poll(0.05))

    # --- requests -----------------------------------------------------------------------

    def keep(self, messages: list) -> None:
        """Messages received meanwhile, kept for the next ``poll``."""
        self._pending.extend(messages)

    def set_message_interval(self, message_id: int, rate_hz: float) -> None:
        self.send(self.conn.mav.command_long_encode(
            self.target_system, self.target_component,
            mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, message_id, 1e6 / rate_hz, 0, 0, 0, 0, 0))

    def timesync(self, ts1_ns: int) -> None:
        """A TIMESYNC request (tc1 = 0; ``companion.timesync``)."""
        self.send(self.conn.mav.timesync_encode(0, ts1_ns))

    def rc_override(self, channels: list[int]) -> None:
        """RC_CHANNELS_OVERRIDE for channels 1-8 (0 releases a channel, 65535 leaves it)."""
        ch = (list(channels) + [0] * 8)[:8]
        mav = self.conn.mav
        if self._override is None or mav.signing.sign_outgoing \
                or mav.send_callback is not None:  # signed, MAVLink 1 or watched: pymavlink
            self.send(mav.rc_channels_override_encode(
                self.target_system, self.target_component, *ch))
            return
        self._send_frame(self._override.frame(
            (self.target_system, self.target_component, *ch, *_NO_EXTENSIONS), mav.seq,
            mav.srcSystem, mav.srcComponent))

    def statustext(self, text: str, severity: int = mavlink.MAV_SEVERITY_INFO) -> None:
        """One STATUSTEXT, or a MAVLink 2 chunked series (id, chunk_seq) if longer than 50
        bytes, so that no reason is cut."""
        data = text.encode()
        if len(data) <= 50:
            self.send(self.conn.mav.statustext_encode(severity, data))
            return
        self._text_id = getattr(self, "_text_id", 0) % 65535 + 1
        chunks = [data[i:i + 50] for i in range(0, len(data), 50)]
        for seq, chunk in enumerate(chunks):
            self.send(self.conn.mav.statustext_encode(severity, chunk, self._text_id, seq))

    def add_monitor(self, connection: str) -> None:
        """``udpout:HOST:PORT``: a ground tool that gets the laws' internals too."""
        m = _NET.match(connection)
        if not m or m.group(1) != "udpout":
            raise LinkError(f"bad monitor {connection!r}: expected udpout:HOST:PORT")
        try:
            self.monitor = mavutil.mavlink_connection(
                connection, source_system=self.sysid, source_component=self.compid,
                dialect="ardupilotmega")
        except (OSError, ValueError) as exc:
            raise LinkError(f"cannot open monitor {connection!r}: {exc}") from exc

    def internal_frames(self, frames: list[bytes]) -> None:
        """Frames of the laws' internals (``companion.internals_wire``): to the tlog in one
        write, and to the monitor if any, never to the vehicle (the autopilot forwards what it
        gets to every other link, a telemetry radio among them)."""
        if self.tlog is not None:
            self.tlog.write_frames(frames)
        if self.monitor is not None:
            try:
                for frame in frames:
                    self.monitor.write(frame)
            except OSError:
                pass  # a ground tool gone away never stops the flight

    def internals(self, time_boot_ms: int, named: list[tuple[bytes, float]],
                  arrays: Sequence[tuple[bytes, int, list[float]]] = ()) -> None:
        """One frame's internals: a NAMED_VALUE_FLOAT per (name, value) (names of at most 10
        bytes), then a DEBUG_FLOAT_ARRAY per (name, array id, data), stamped with the frame's
        vehicle time (DEBUG_FLOAT_ARRAY: in microseconds)."""
        wire = self._wire
        frames = wire.named_value_floats(time_boot_ms, named)
        for name, array_id, data in arrays:
            frames.append(wire.debug_float_array(time_boot_ms * 1000, name, array_id, data))
        self.internal_frames(frames)

    def command_ack(self, command: int, result: int, target_system: int,
                    target_component: int) -> None:
        self.send(self.conn.mav.command_ack_encode(command, result, 0, 0, target_system,
                                                   target_component))

    def close(self) -> None:
        if self.tlog is not None:
            self.tlog.close()
        if self.monitor is not None:
            self.monitor.close()
        self.conn.close()
