"""The fake vehicle's MAVLink wire (the only pymavlink module of plant_bridge): the dialect,
endpoints, datagram transport, parsing and signing.

- Endpoints: ``udpout:|udpin:|udp:|tcp:|tcpin:HOST:PORT``, or an open datagram connection (an
  end of the in-memory pipe of ``mission.pipe``). A udpin endpoint answers every address that
  has sent it a datagram.
- Robustness: every datagram is parsed on its own (a truncated frame never swallows the next
  datagram); garbage, bad CRCs, unknown ids and parser exceptions are counted, never raised. A
  datagram of whole frames none of which the vehicle acts on (``HANDLED_IDS``) is counted and
  not decoded.
- Speed: the vehicle's messages are packed by ``mavlink2_frames`` from the layouts built here
  from pymavlink's dialect (``wire_layout``: the same bytes, sequence numbers and signatures as
  pymavlink's), except those with numeric arrays; a datagram of one unsigned frame is unpacked
  there too on a link without signing. pymavlink does everything else.
- MAVLink2 signing (optional): outgoing frames signed; unsigned frames rejected except
  RADIO_STATUS (ArduPilot's accept list); wrong-key and replayed (timestamp not increasing per
  link/sysid/compid, or a new stream more than 60 s old) frames rejected; each counted. The
  signature is checked before the timestamp, as ArduPilot does, so a forged frame cannot advance
  a stream's timestamp.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import os
import socket
import struct
from dataclasses import dataclass, field

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

mavutil.set_dialect("ardupilotmega")
mavlink = mavutil.mavlink

from plant_bridge.link_counters import Counters  # noqa: E402
from plant_bridge.link_impairment import ImpairedDirection  # noqa: E402
from plant_bridge.mavlink2_frames import Layout, layout, pack, unpack  # noqa: E402

UNSIGNED_ACCEPT = (mavlink.MAVLINK_MSG_ID_RADIO_STATUS, mavlink.MAVLINK_MSG_ID_RADIO)
HANDLED_IDS = frozenset({
    mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE,
    mavlink.MAVLINK_MSG_ID_COMMAND_LONG, mavlink.MAVLINK_MSG_ID_COMMAND_INT,
    mavlink.MAVLINK_MSG_ID_SET_MODE, mavlink.MAVLINK_MSG_ID_PARAM_REQUEST_LIST,
    mavlink.MAVLINK_MSG_ID_PARAM_REQUEST_READ, mavlink.MAVLINK_MSG_ID_PARAM_SET,
    mavlink.MAVLINK_MSG_ID_REQUEST_DATA_STREAM, mavlink.MAVLINK_MSG_ID_MISSION_REQUEST_LIST,
    mavlink.MAVLINK_MSG_ID_MISSION_COUNT, mavlink.MAVLINK_MSG_ID_MISSION_CLEAR_ALL,
    mavlink.MAVLINK_MSG_ID_MISSION_REQUEST_INT, mavlink.MAVLINK_MSG_ID_MISSION_REQUEST,
    mavlink.MAVLINK_MSG_ID_TIMESYNC})
"""The messages the vehicle decodes: those it acts on, and HEARTBEAT (a peer is there)."""
BURST_BYTES = 16384
"""The largest datagram an impaired downlink sends what is due at once in."""

VALID_PREFIXES = ("udpout:", "udpin:", "udp:", "tcp:", "tcpin:")
DATAGRAM_KINDS = ("udpin", "udpout", "pipe")


def check_endpoint(spec: str) -> None:
    """ValueError unless ``spec`` is ``udpout:|udpin:|udp:|tcp:|tcpin:HOST:PORT``."""
    if not spec.startswith(VALID_PREFIXES):
        raise ValueError(f"connection {spec!r} must start with one of {', '.join(VALID_PREFIXES)}")
    rest = spec.split(":", 1)[1]
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"connection {spec!r} must be PREFIX:HOST:PORT with 0 < PORT < 65536")


@dataclass
class Link:
    """One endpoint: a pymavlink connection used for its sockets and its MAVLink codec, with
    the stream schedule of this link (message id -> interval and next due time, us)."""

    spec: str
    index: int
    conn: object
    kind: str
    counters: Counters
    clients: set = field(default_factory=set)
    intervals_us: dict[int, int] = field(default_factory=dict)
    next_due_us: dict[int, int] = field(default_factory=dict)
    param_queue: list[int] = field(default_factory=list)
    alive: bool = True
    downlink: ImpairedDirection | None = None
    """When set and active, what this link sends waits in it (``flush`` sends what is due)."""
    clock_s: float = 0.0
    """The sim time at which what is sent now enters ``downlink``."""

    @property
    def mav(self):  # noqa: ANN201 - pymavlink MAVLink codec
        return self.conn.mav

    def sockets(self) -> list[socket.socket]:
        c = self.conn
        if self.kind == "tcpin":
            return [c.port] if c.port is not None else [c.listen]
        return [c.port] if getattr(c, "port", None) is not None else []

    # ------------------------------------------------------------------ transport
    def send(self, msg: object, addr: tuple | None = None) -> None:
        """Send the pymavlink message ``msg``: to ``addr`` (a udpin client), or to all this
        link's peers; through the impaired downlink if there is one."""
        if not self.alive:
            return
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self._put(buf, addr, msg.get_msgId())

    def send_fields(self, msgid: int, fields: tuple, addr: tuple | None = None) -> None:
        """Send message ``msgid`` made of ``fields`` (the arguments of its pymavlink encoder) as
        ``send`` does: packed by ``mavlink2_frames`` (the same bytes, the same sequence number
        and signing state) unless it has a numeric array field, which pymavlink packs."""
        if not self.alive:
            return
        lay = wire_layout(msgid)
        if lay is None:
            self.send(mavlink.mavlink_map[msgid](*fields), addr)
            return
        mav = self.conn.mav
        signing = mav.signing
        buf = pack(lay, fields, mav.seq, mav.srcSystem, mav.srcComponent,
                   signing if signing.sign_outgoing else None)
        mav.seq = (mav.seq + 1) % 256
        self._put(buf, addr, msgid)

    def _put(self, buf: bytes, addr: tuple | None, msgid: int) -> None:
        if self.downlink is not None and self.downlink.settings.active:
            self.downlink.submit(self.clock_s, len(buf), msgid, (buf, addr, msgid))
        else:
            self.write(buf, addr)

    def flush(self, t_s: float) -> list[int]:
        """Send what the impaired downlink holds due by ``t_s``, each destination's run of
        messages as one datagram (up to ``BURST_BYTES``), as a byte-stream link delivers what
        arrives at once: a reader gets frames bunched by the jitter in one read, whatever its
        wall timing (a lockstep flight repeats). The message ids sent."""
        if self.downlink is None:
            return []
        sent: list[int] = []
        burst: list[bytes] = []
        size, to = 0, None
        for buf, addr, msgid in self.downlink.due(t_s):
            if burst and (addr != to or size + len(buf) > BURST_BYTES):
                self.write(b"".join(burst), to)
                burst, size = [], 0
            burst.append(buf)
            size, to = size + len(buf), addr
            sent.append(msgid)
        if burst:
            self.write(b"".join(burst), to)
        return sent

    def write(self, buf: bytes, addr: tuple | None = None) -> None:
        """Put one datagram on the wire."""
        if not self.alive:
            return
        try:
            if self.kind == "udpin":
                targets = [addr] if addr is not None else list(self.clients)
                for a in targets:
                    self.conn.port.sendto(buf, a)
            elif self.kind == "tcpin":
                if self.conn.port is not None:
                    self.conn.port.send(buf)
            else:
                self.conn.write(buf)
        except OSError:
            self.counters.tx_errors += 1

    def recv(self) -> tuple[bytes | None, tuple | None]:
        """One datagram (or TCP chunk) and its sender, or (None, None) when nothing is there."""
        c = self.conn
        try:
            if self.kind == "pipe":
                return c.recv() or None, None
            if self.kind in ("udpin", "udpout"):
                data, addr = c.port.recvfrom(65535)
                if self.kind == "udpin":
                    self.clients.add(addr)
                    return data, addr
                return data, None
            if self.kind == "tcpin" and c.port is None:
                c.port, _ = c.listen.accept()
                c.port.setblocking(False)
                c.port.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                return None, None
            data = c.port.recv(4096)
            if not data:  # peer closed
                if self.kind == "tcpin":
                    c.port.close()
                    c.port = None
                    self.mav.buf = bytearray()
                    self.mav.buf_index = 0
                else:
                    self.alive = False
                return None, None
            return data, None
        except (BlockingIOError, InterruptedError):
            return None, None
        except OSError:
            if self.kind == "tcpin" and c.port is not None:
                c.port.close()
                c.port = None
            elif self.kind == "tcp":
                self.alive = False
            return None, None

    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass
        self.alive = False

    # ------------------------------------------------------------------ parsing
    def parse(self, data: bytes) -> list[object]:
        """The valid messages in ``data``; everything else counted."""
        mav = self.mav
        datagram = self.kind in DATAGRAM_KINDS
        if datagram and only_unhandled(data):
            self.counters.ignored += 1
            return []
        msgs = self._unpacked(data) if datagram else None
        if msgs is None:
            try:
                msgs = mav.parse_buffer(data) or []
            except Exception:  # noqa: BLE001 - a parser bug must never stop the vehicle
                self.counters.parser_exceptions += 1
                msgs = []
        if datagram:  # one datagram = whole frames: a truncated frame must not eat the next one
            if mav.buf_len() > 0:
                self.counters.truncated += 1
            mav.buf = bytearray()
            mav.buf_index = 0
            mav.expected_length = mavlink.HEADER_LEN_V1 + 2
            mav.have_prefix_error = False
        good = []
        for m in msgs:
            t = m.get_type()
            if t == "BAD_DATA":
                self.counters.count_bad(getattr(m, "reason", ""))
            elif t.startswith("UNKNOWN_"):
                self.counters.unknown_msgid += 1
            else:
                self.counters.messages += 1
                good.append(m)
        return good

    def _unpacked(self, data: bytes) -> list[object] | None:
        """``data`` as the one message ``mavlink2_frames.unpack`` decodes (the object and the
        codec's counters as pymavlink's ``parse_buffer`` leaves them), when the link does not
        check signatures and pymavlink would call nothing back; else None."""
        mav = self.mav
        if (len(data) < 12 or data[0] != 0xFD or mav.signing.secret_key is not None
                or mav.callback is not None or mavlink.MAVLINK_IGNORE_CRC):
            return None
        msgid = data[7] | data[8] << 8 | data[9] << 16
        lay = wire_layout(msgid) if msgid in mavlink.mavlink_map else None
        got = unpack(lay, data) if lay is not None else None
        if got is None:
            return None
        m = mavlink.mavlink_map[msgid](*got.fields)
        buf = bytearray(data)
        m._signed = False
        m._msgbuf = buf
        m._payload = buf[6:-2]
        m._crc = got.crc
        m._header = mavlink.MAVLink_header(msgid, 0, got.compat_flags, got.length, got.seq,
                                           got.sysid, got.compid)
        mav.total_bytes_received += len(data)
        mav.total_packets_received += 1
        return [m]

    # ------------------------------------------------------------------ signing
    def setup_signing(self, key: bytes) -> None:
        """Sign outgoing frames with ``key``; check incoming ones in ArduPilot's order."""
        guard = _SigningGuard(self, key)
        self.conn.setup_signing(key, sign_outgoing=True, allow_unsigned_callback=guard.unsigned,
                                link_id=self.index)
        self.mav.check_signature = guard.check


class _SigningGuard:
    """Replaces pymavlink's signature check (which records the stream timestamp before it checks
    the signature, so a forged frame could block the genuine stream)."""

    def __init__(self, link: Link, key: bytes) -> None:
        self.link = link
        self.key = key
        self.failed = False

    def check(self, msgbuf: bytearray, src_system: int, src_component: int) -> bool:
        counters, signing = self.link.counters, self.link.mav.signing
        if hashlib.sha256(self.key + bytes(msgbuf[:-6])).digest()[:6] != bytes(msgbuf[-6:]):
            counters.bad_signature += 1
            self.failed = True
            return False
        tlow, thigh = struct.unpack("<IH", bytes(msgbuf[-12:-6]))
        ts = tlow + (thigh << 32)
        stream = (msgbuf[-13], src_system, src_component)
        last = signing.stream_timestamps.get(stream)
        if (last is not None and ts <= last) or (last is None
                                                 and ts + 6000 * 1000 < signing.timestamp):
            counters.replayed += 1
            self.failed = True
            return False
        signing.stream_timestamps[stream] = ts
        signing.timestamp = max(signing.timestamp, ts)
        return True

    def unsigned(self, mav: object, msgid: int) -> bool:
        if self.failed:  # pymavlink asks after a failed check too: counted there
            self.failed = False
            return msgid in UNSIGNED_ACCEPT
        if msgid in UNSIGNED_ACCEPT:
            return True
        self.link.counters.unsigned_rejected += 1
        return False


@functools.cache
def wire_layout(msgid: int) -> Layout | None:
    """The ``mavlink2_frames`` layout of message ``msgid`` from pymavlink's dialect (struct
    format, argument and wire order, extension defaults, CRC_EXTRA), or None for a message
    with an array field other than a string (``char[n]``, packed from bytes)."""
    cls = mavlink.mavlink_map[msgid]
    types = dict(zip(cls.fieldnames, cls.fieldtypes, strict=True))
    if any(n and types[name] != "char"
           for name, n in zip(cls.ordered_fieldnames, cls.array_lengths, strict=True)):
        return None
    args = list(inspect.signature(cls.__init__).parameters.values())[1:]
    return layout(msgid, cls.crc_extra, cls.unpacker.format, list(cls.fieldnames),
                  list(cls.ordered_fieldnames),
                  tuple(a.default for a in args if a.default is not a.empty))


def open_link(spec: str | mavutil.mavfile, index: int, sysid: int, counters: Counters) -> Link:
    """Open one endpoint; ValueError with a one-line reason on failure.

    ``spec`` may also be an open pymavlink connection whose ``datagrams`` attribute is true
    (an end of the in-memory pipe of ``mission.pipe``): it is used as it is, kind ``pipe``,
    each write and each read one datagram, as on UDP.
    """
    if not isinstance(spec, str):
        if not getattr(spec, "datagrams", False):
            raise ValueError(f"endpoint {spec!r} is neither a connection string nor a "
                             "datagram connection")
        spec.mav.srcSystem = sysid
        spec.mav.srcComponent = mavlink.MAV_COMP_ID_AUTOPILOT1
        spec.mav.robust_parsing = True
        return Link(spec=spec.address, index=index, conn=spec, kind="pipe", counters=counters)
    check_endpoint(spec)
    kind = spec.split(":", 1)[0]
    if kind == "udp":
        kind = "udpin"
    try:
        conn = mavutil.mavlink_connection(
            spec, source_system=sysid, source_component=mavlink.MAV_COMP_ID_AUTOPILOT1,
            dialect="ardupilotmega", retries=0, reconnect_delay=0.1, input=True,
        )
    except (OSError, ValueError) as e:
        raise ValueError(f"cannot open {spec!r}: {e}") from None
    conn.mav.robust_parsing = True
    return Link(spec=spec, index=index, conn=conn, kind=kind, counters=counters)


def only_unhandled(data: bytes) -> bool:
    """True if ``data`` is one or more whole MAVLink frames (by their headers) whose ids are all
    outside ``HANDLED_IDS``; anything else (a handled id, garbage, a cut frame) goes to the
    parser, which checks and counts it."""
    i, size = 0, len(data)
    while i < size:
        if data[i] == 0xFD and i + 10 <= size:
            msgid = data[i + 7] | data[i + 8] << 8 | data[i + 9] << 16
            i += 12 + data[i + 1] + (13 if data[i + 2] & 1 else 0)
        elif data[i] == 0xFE and i + 6 <= size:
            msgid = data[i + 5]
            i += 8 + data[i + 1]
        else:
            return False
        if msgid in HANDLED_IDS or i > size:
            return False
    return size > 0
