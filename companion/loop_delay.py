"""The loop's delay measured in flight (issue 12 item 2): the link + autopilot part from our
overrides to the SERVO_OUTPUT_RAW that reports them, the actuator part after the servo command
identified from the aircraft's response (``companion.actuator_delay``).

Link part (``LinkDelayMeter``). Clocks: the vehicle's time stamps (ATTITUDE.time_boot_ms,
SERVO_OUTPUT_RAW.time_usec) against the companion's clock (monotonic; in lockstep the newest
frame's stamp), aligned by TIMESYNC round trips once the vehicle answers them
(``companion.timesync``: from the newest frame heard, its mean latency and the fitted rate,
so that a vehicle clock running at another rate than ours, SITL at ``--speedup``, a lockstep
simulator we were not told of, a crystal 100 ppm off, is followed; a symmetric link gives the
offset unbiased). Every figure here is in vehicle time, the clock the aircraft's dynamics and
the laws' frames run on (an interval d of ours is ``d * rate`` of it): a link sample is a
servo report's stamp less our send mapped onto the vehicle's clock, the downlink the round
trips' (``ClockSync.downlink_s``; in lockstep each ATTITUDE's receipt mapped less its stamp,
the mean of the last ``KEEP``). A rate the round trips refuse (``ClockSync.refusal``) maps
nothing: no sample, no estimate, and ``LoopDelay.refusal`` keeps the companion from engaging.
Until TIMESYNC is answered, or with a vehicle that answers none, by the fallback, which assumes
our rate (1): the offset ``t_rx - t_vehicle`` of each ATTITUDE,
min-filtered over the last ``OFFSET_WINDOW_S`` of receipts, the clock offset plus the *least*
downlink latency of that window, which makes sent times look that much earlier, i.e. the
link part that much longer (in lockstep: by the mean downlink latency less its least, as
the vehicle is that far ahead of the newest stamp when we send). ``clock`` says which is in
use. A sending time t on our clock is vehicle time ``t - offset``. The receipts cannot give a
rate (their latency and the clock's run are one slope): with a vehicle clock faster than
ours the newest receipt holds the minimum, so the offset is the newest frame's and a send is
off by ``(rate - 1)`` times our compute time (a lockstep simulator at 10x: ~10 ms); slower,
the window's oldest, off by up to ``OFFSET_WINDOW_S * (1 - rate)`` (SITL at 0.5x: 1 s, which
the margin gate refuses; a crystal 100 ppm slow: 0.2 ms).

An override is a probe when the servo PWM it implies (through the vehicle's RC and SERVO
ranges, ``ChannelMap``) differs by more than ``DISTINCT_PWM`` on some channel from every
override sent in the last ``MATCH_WINDOW_S``: a repeated PWM would be ambiguous. The first
SERVO_OUTPUT_RAW at or after its sending that reports it on every channel (within
``MATCH_PWM``) gives one sample: ``t_report - report interval - t_sent``. A report at t shows
the output in force over the interval before it (the fake vehicle: the frame that just ended;
ArduPilot: since some time after the previous report), so ``t_report - interval`` is when the
command went into force at the earliest, the same convention as the applied input's
(``companion.input_delay``: report R_k held over [t_{k-1}, t_k)); on the fake vehicle it is
exact. The link part is the mean of the last ``KEEP`` samples without their highest and
lowest tenth (a jittered link's delay is a spread, its mean what the loop sees on average;
never below 0), ready from ``MIN_SAMPLES``. With the clocks aligned by TIMESYNC the downlink
part is measured too (above; the receipts' offset cannot see it).

Published: every frame the internals ``dly_link``, ``dly_act``, ``dly_tot`` (s, NaN while
unknown), ``dly_conf``, ``dly_ready``, ``dly_used`` (the delay the laws' applied input has,
NaN while not flying), ``dly_sync`` (1: clocks by TIMESYNC, 0: by receipts) and ``dly_down``
(the downlink part, NaN unless by TIMESYNC) to the tlog
and monitor (``Link.internals``, in one write); a TIMESYNC request every
``timesync.REQUEST_EVERY_S`` of vehicle time (in lockstep at an ATTITUDE, before its override;
free-running after the frame's override, off the latency path); a
STATUSTEXT when the estimate first becomes ready and when its total moves by more than
``ANNOUNCE_STEP_S`` from the last one said. With ``[actuators] input_delay_s = "auto"`` the
laws' applied input follows the actuator part once it is ready (``InputDelayLine.set_delay``).
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from .actuator_delay import ActuatorDelayEstimator
from .actuators import SURFACES, ChannelMap
from .controller_config import ControllerConfig
from .delay_estimate import DelayEstimate
from .input_delay import InputDelayLine
from .telemetry import servo_pwm
from .timesync import ClockSync, trimmed_mean

OFFSET_WINDOW_S = 2.0
MATCH_WINDOW_S = 0.5
DISTINCT_PWM = 2
MATCH_PWM = 1
KEEP = 100
MIN_SAMPLES = 10
ANNOUNCE_STEP_S = 0.01
_WRAP_S = 2.0 ** 32 / 1e6  # SERVO_OUTPUT_RAW.time_usec is 32 bits
PUBLISHED = tuple(name.encode() for name in ("dly_link", "dly_act", "dly_tot", "dly_conf",
                                             "dly_ready", "dly_used", "dly_sync", "dly_down"))
"""The NAMED_VALUE_FLOATs of every frame (module docstring), in this order."""


@dataclass(frozen=True)
class _Probe:
    t_sent: float  # vehicle seconds
    servo: dict[int, int]  # servo index (1-based) -> the PWM it should report


class LinkDelayMeter:
    """Overrides sent against the servo reports that first show them (module docstring)."""

    def __init__(self, rate_hz: float, lockstep: bool = False) -> None:
        self.frame_s = 1.0 / rate_hz
        self.sync = ClockSync(lockstep)
        self._offsets: deque[tuple[float, float]] = deque()  # (t_rx, offset), offset rising
        self._last_vehicle = -math.inf
        self._recent: deque[_Probe] = deque()  # every override of the match window
        self._pending: deque[_Probe] = deque()  # probes not yet reported
        self._last_report: float | None = None
        self._intervals: deque[float] = deque(maxlen=9)
        self.samples: deque[float] = deque(maxlen=KEEP)
        self._downlink: deque[float] = deque(maxlen=KEEP)
        self._clock = self.clock  # the alignment the samples were taken with
        # samples and downlink latencies taken so far: the means are computed once per change
        self._taken = self._downlinks = 0
        self._estimate: tuple[tuple, float | None] = ((), None)
        self._downlink_mean: tuple[tuple, float | None] = ((), None)
        # the servo PWM each (surface, override PWM) implies, for the channel map it holds for
        self._servo_of: tuple[ChannelMap | None, dict[tuple[str, int], int]] = (None, {})

    @property
    def estimate_s(self) -> float | None:
        key = (self._taken, len(self.samples))
        if key != self._estimate[0]:
            self._estimate = key, self._trimmed_mean()
        return self._estimate[1]

    def _trimmed_mean(self) -> float | None:
        if len(self.samples) < MIN_SAMPLES:
            return None
        return max(0.0, trimmed_mean(self.samples))

    def received(self, t_vehicle: float, t_rx: float) -> None:
        """A frame stamped ``t_vehicle`` (s) arrived at ``t_rx`` on our clock."""
        if t_vehicle < self._last_vehicle - 1.0:  # the vehicle restarted: a new clock
            self._offsets.clear()
            self.sync.reset()
            self._downlink.clear()
            self._pending.clear()
            self._recent.clear()
            self._last_report = None
        self._last_vehicle = t_vehicle
        self.sync.heard(t_vehicle, t_rx)
        offset = t_rx - t_vehicle
        q = self._offsets
        while q and q[-1][1] >= offset:
            q.pop()
        q.append((t_rx, offset))
        while q[0][0] < t_rx - OFFSET_WINDOW_S:
            q.popleft()
        if self.sync.ready and self.sync.lockstep:
            self._downlink.append(self.sync.vehicle_s(t_rx) - t_vehicle)
            self._downlinks += 1

    @property
    def downlink_s(self) -> float | None:
        """Mean downlink latency of the last ATTITUDEs, vehicle s (None unless clocks by
        TIMESYNC; free-running: ``ClockSync.downlink_s``, never below 0)."""
        if not self.sync.ready:
            return None
        if not self.sync.lockstep:
            return max(0.0, self.sync.downlink_s)
        if not self._downlink:
            return None
        key = (self._downlinks, len(self._downlink))
        if key != self._downlink_mean[0]:
            self._downlink_mean = key, max(0.0, sum(self._downlink) / len(self._downlink))
        return self._downlink_mean[1]

    @property
    def clock(self) -> str:
        """How the clocks are aligned: "timesync" or "receipt" (the fallback)."""
        return "timesync" if self.sync.ready else "receipt"

    def vehicle_time(self, t: float) -> float | None:
        """Our clock's ``t`` on the vehicle's clock (None before any frame, and with a clock
        rate the round trips refuse: ``ClockSync.refusal``)."""
        if self.sync.ready:
            return self.sync.vehicle_s(t)
        if self.sync.refusal:
            return None
        return t - self._offsets[0][1] if self._offsets else None

    def sent(self, t: float, channels_pwm: list[int], channels: ChannelMap) -> None:
        """An override went out at ``t`` (our clock) with these RC channel PWMs (the samples
        of the receipts' alignment are dropped when TIMESYNC takes over)."""
        if self.clock != self._clock:
            self._clock = self.clock
            self.samples.clear()
            self._pending.clear()
        t_sent = self.vehicle_time(t)
        if t_sent is None:
            return
        if channels is not self._servo_of[0]:
            self._servo_of = (channels, {})
        known = self._servo_of[1]
        servo = {}
        for surface in SURFACES:
            pwm = channels_pwm[channels.rc_channel[surface] - 1]
            if not 0 < pwm < 65535:
                continue
            out = known.get((surface, pwm))
            if out is None:
                out = known[surface, pwm] = _servo_pwm(channels, surface, pwm)
            servo[channels.servo_index[surface]] = out
        if not servo:
            return
        probe = _Probe(t_sent, servo)
        while self._recent and self._recent[0].t_sent < t_sent - MATCH_WINDOW_S:
            self._recent.popleft()
        if all(any(abs(p.servo.get(i, -99) - v) > DISTINCT_PWM for i, v in servo.items())
               for p in self._recent):
            self._pending.append(probe)
        self._recent.append(probe)

    def servo(self, t_report: float, servo_pwm: list[int]) -> None:
        """A SERVO_OUTPUT_RAW stamped ``t_report`` (vehicle s) reporting ``servo_pwm``."""
        if self._last_report is not None and 0.0 < t_report - self._last_report < 1.0:
            self._intervals.append(t_report - self._last_report)
        self._last_report = t_report
        interval = sorted(self._intervals)[len(self._intervals) // 2] if self._intervals \
            else self.frame_s
        pending = self._pending
        while pending and t_report - pending[0].t_sent > MATCH_WINDOW_S:
            pending.popleft()  # never reported (lost, or overtaken by the next override)
        for i, probe in enumerate(pending):
            if t_report < probe.t_sent:
                break
            if all(abs(servo_pwm[n - 1] - v) <= MATCH_PWM for n, v in probe.servo.items()):
                self.samples.append(t_report - interval - probe.t_sent)
                self._taken += 1
                for _ in range(i + 1):
                    pending.popleft()
                return


def _servo_pwm(channels: ChannelMap, surface: str, pwm: int) -> int:
    """The servo PWM an RC override of ``pwm`` on ``surface``'s channel implies."""
    rc, out = channels.rc_range[surface], channels.servo_range[surface]
    return (out.range_to_pwm(rc.pwm_to_range(pwm)) if surface == "throttle"
            else out.angle_to_pwm(rc.pwm_to_angle(pwm)))


def _unwrap(t_s: float, near_s: float) -> float:
    """A 32-bit microsecond stamp as the time nearest ``near_s`` (both s)."""
    return t_s + round((near_s - t_s) / _WRAP_S) * _WRAP_S


class LoopDelay:
    """The loop's delay: fed the vehicle's messages and our overrides, ``estimate`` out."""

    def __init__(self, config: ControllerConfig, lockstep: bool = False, link=None) -> None:
        """``lockstep``: the vehicle is a simulator whose clock waits for our answers; our
        clock is then the newest frame's stamp, so that the estimate, and every decision taken
        on it, repeats exactly. ``link``: where TIMESYNC requests go (``Link.timesync``;
        None: none sent)."""
        self._out = link
        self.lockstep = lockstep
        self.auto = config.actuators.auto
        self.told_s = 0.0 if self.auto else float(config.actuators.input_delay_s)
        self.actuator = ActuatorDelayEstimator(config.lateral.A_p, config.lateral.B_p,
                                               config.rate_hz)
        self.link = LinkDelayMeter(config.rate_hz, lockstep)
        self._vehicle_s = 0.0
        self._said: float | None = None  # the total last announced
        self._said_refusal: str | None = None  # the refusal in force when last announced

    @property
    def refusal(self) -> str | None:
        """Why no loop delay can be measured (a vehicle clock rate outside
        ``timesync.RATE_RANGE``): a reason not to engage, or None."""
        return self.link.sync.refusal

    @property
    def estimate(self) -> DelayEstimate:
        """The delay as measured so far."""
        link, actuator = self.link.estimate_s, self.actuator.estimate_s
        return DelayEstimate(link_s=link, actuator_s=actuator,
                             confidence=self.actuator.confidence,
                             ready=link is not None and actuator is not None,
                             downlink_s=self.link.downlink_s)

    @property
    def in_force(self) -> DelayEstimate:
        """The delay to act on: the measured one; a number the file tells (``input_delay_s``
        > 0) stands for the actuator part (confidence 1), the link part measured (0 until it
        is)."""
        if self.auto or not self.told_s:
            return self.estimate
        return DelayEstimate(link_s=self.link.estimate_s or 0.0, actuator_s=self.told_s,
                             confidence=1.0, ready=True, downlink_s=self.link.downlink_s)

    def message(self, msg, t_rx: float, channels: ChannelMap) -> None:
        """One accepted message from the vehicle (ATTITUDE, AOA_SSA, SERVO_OUTPUT_RAW and
        TIMESYNC used)."""
        kind = msg.get_type()
        if kind == "ATTITUDE":
            self._vehicle_s = msg.time_boot_ms / 1000.0
            self.link.received(self._vehicle_s, self._ours(t_rx))
            if self.lockstep:
                self._request_clock()
            self.actuator.add_state(self._vehicle_s, msg.rollspeed, msg.yawspeed, msg.roll)
        elif kind == "AOA_SSA":
            self.actuator.add_sideslip(_unwrap(msg.time_usec / 1e6, self._vehicle_s),
                                       math.radians(msg.SSA))
        elif kind == "SERVO_OUTPUT_RAW":
            t = _unwrap(msg.time_usec / 1e6, self._vehicle_s)
            pwm = servo_pwm(msg)
            applied = channels.applied(pwm)
            self.actuator.add_input(t, applied["aileron"], applied["rudder"])
            self.link.servo(t, pwm)
        elif kind == "TIMESYNC":
            self.link.sync.answered(msg.tc1, msg.ts1, self._ours(t_rx))

    def sent(self, t: float, channels_pwm: list[int], channels: ChannelMap) -> None:
        """An override went out at ``t`` (our monotonic clock)."""
        self.link.sent(self._ours(t), channels_pwm, channels)

    def _ours(self, t: float) -> float:
        """Our clock at monotonic ``t``: in lockstep the newest frame's stamp (``__init__``)."""
        return self._vehicle_s if self.lockstep else t

    def _request_clock(self) -> None:
        """A TIMESYNC request when one is due. In lockstep at the frame's ATTITUDE, before its
        override, so that the vehicle, which waits for the override, has the request before it
        goes on: handled in the frame it came in, whatever the wall time (lockstep repeats).
        Free-running after the override (``frame``): its send (which wakes the vehicle's
        process on one machine) is then not part of the frame's latency."""
        sync = self.link.sync
        if self._out is not None and sync.request_due(self._vehicle_s):
            self._out.timesync(sync.sent(self._ours(time.monotonic())))

    def frame(self, link, time_boot_ms: int,
              applied_delay: InputDelayLine | None, announce: Callable[[str], None]) -> None:
        """Once a frame, after the override went out: evaluate when due, hand the actuator
        part to ``applied_delay`` (the flying controller's ``InputDelayLine``, or None) when
        "auto", publish, and ``announce`` the news, if any (free-running: and the TIMESYNC
        request, if due)."""
        if not self.lockstep:
            self._request_clock()
        self.actuator.update()
        est = self.estimate
        if self.auto and applied_delay is not None and est.actuator_s is not None \
                and applied_delay.delay_s != est.actuator_s:
            applied_delay.set_delay(est.actuator_s)
        used = applied_delay.delay_s if applied_delay is not None else None
        values = (est.link_s, est.actuator_s, est.total_s, est.confidence, float(est.ready),
                  used, float(self.link.clock == "timesync"), est.downlink_s)
        link.internals(time_boot_ms, [(name, math.nan if value is None else value)
                                      for name, value in zip(PUBLISHED, values, strict=True)])
        refusal = self.refusal
        if refusal and not self._said_refusal:
            announce(f"clocks: {refusal}: not engaging")  # once while it lasts
        self._said_refusal = refusal
        news = self._news(est)
        if news:
            announce(news)

    def _news(self, est: DelayEstimate) -> str | None:
        if not est.ready:
            return None
        total = est.total_s
        first = self._said is None
        if not first and abs(total - self._said) <= ANNOUNCE_STEP_S:
            return None
        was = "" if first else f", was {self._said * 1000:.0f} ms"
        self._said = total
        use = " (the laws' applied input follows the actuator part)" if self.auto else ""
        return (f"loop delay {'measured' if first else 'now'} {total * 1000:.0f} ms: link "
                f"{est.link_s * 1000:.0f} + actuator {est.actuator_s * 1000:.0f} ms, "
                f"confidence {est.confidence:.2f}, clocks by {self.link.clock}{was}{use}")
