"""The fake vehicle's run loop: plant + autopilot face + clock + fault schedule + truth log.

One control frame (``1/rate_hz`` of sim time):

1. the clock waits (servicing the link) until the frame may start;
2. faults due by the frame's start time are applied to the plant;
3. the face turns mode, overrides and the stabilizer into ``Controls``;
4. the plant integrates ``n`` steps of ``plant.dt_s`` (``n`` alternates so that the frame
   boundaries stay on the integration grid on average, e.g. 2, 3, 2, 3, 2 at 50 Hz / 120 Hz:
   step ``k`` ends at integration step ``round(k * sim_rate / rate)``);
5. a touchdown is announced by STATUSTEXT (``plant_bridge.ground_contact``); a crash is marked
   in the truth log (``crashed`` = 1 in its row) and ends the run after this frame;
6. the truth log gets one row; the face publishes what is due at the new frame time.

Telemetry time stamps are the frame time ``k / rate_hz`` (not wall time) in every clock mode, so
that the same inputs give the same flight and the same log in real time, speed-up and lockstep.
``request_stop`` (from a signal handler) ends the loop at the next frame boundary; the truth log is
flushed every second of sim time and closed on exit, so nothing already written is lost.

``wait_for_companion_s`` (deterministic starts): before frame 1 the bridge holds at frame 0,
servicing the link and re-sending the heartbeat and every stream due at frame 0, until the
first accepted RC_CHANNELS_OVERRIDE arrives or the wait runs out (then it goes on as without it).
The number of frames flown before the companion answers is then zero, whatever the wall time.
Re-sends: every ``HOLD_RESEND_S`` (0.2 s wall) until a peer has sent anything (a udpin peer that
binds late hears frame 0; it cannot speak first); then once the stream intervals changed (the
companion asked for its streams: they are due at frame 0, and every flight's start waits for
them) and stayed so for ``HOLD_STREAMS_QUIET_S`` (0.05 s: the companion's burst of requests
is one change, answered by one re-send, however its datagrams were spread over the reads),
and otherwise only every ``HOLD_IDLE_RESEND_S`` (1 s), so that a companion building
its controller on the frame that engaged it (170 ms measured under load) is not sent frame 0
again before it answered (it would fly frame 0 twice, and its answer to the repeat would
pace frame 2). In a re-send ATTITUDE, the message a companion frames on, goes last, after the
rest of frame 0: a companion that frames on ATTITUDE finds the frame complete and fresh,
however far apart the re-sends are (in normal frames ATTITUDE leads, as in ArduPlane's EXTRA1
stream).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from plant_bridge.aircraft import AircraftPlant, AircraftState, Controls
from plant_bridge.autopilot_face import AutopilotFace
from plant_bridge.clock import FrameClock
from plant_bridge.fault_schedule import FaultSchedule
from plant_bridge.ground_contact import GroundContact, Touchdown
from plant_bridge.link_impairment import LINK_PARAMS
from plant_bridge.mavlink_wire import mavlink
from plant_bridge.truth_log import TruthLog


@dataclass
class RunSummary:
    """What a run did (for the CLI and the benchmark)."""

    frames: int = 0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    integration_steps: int = 0
    faults_applied: list[str] = field(default_factory=list)
    counters: dict[str, int] = field(default_factory=dict)
    overruns: int = 0
    lockstep_timeouts: int = 0
    companion_wait_s: float = 0.0
    """Wall time held at frame 0 waiting for the companion (``wait_for_companion_s``)."""
    companion_arrived: bool = False
    touchdowns: list[str] = field(default_factory=list)
    crash: Touchdown | None = None
    """The touchdown that ended the run, if it crashed."""

    @property
    def real_time_factor(self) -> float:
        """Sim seconds per wall second."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else float("inf")


HOLD_RESEND_S = 0.2
"""Wall seconds between re-sends of frame 0 while holding, until a peer speaks."""
HOLD_STREAMS_QUIET_S = 0.05
"""Wall seconds without a further change of the stream intervals after which frame 0 is
re-sent for the changed ones."""
HOLD_IDLE_RESEND_S = 1.0
"""Wall seconds between re-sends of frame 0 once a peer has spoken (streams unchanged)."""
FRAME_MESSAGE = mavlink.MAVLINK_MSG_ID_ATTITUDE
"""The message a companion runs its frame on: re-sent last during the hold."""
_NOT_DUE_US = 1 << 62
_ROW_TAIL = ("mode", "armed", "rc_roll_pwm", "rc_pitch_pwm", "rc_throttle_pwm", "rc_yaw_pwm",
             "cmd_aileron", "cmd_elevator", "cmd_rudder", "cmd_throttle", "crashed")


class _FaultTarget:
    """Where a scheduled fault goes: the link impairments to the face, the rest to the plant."""

    def __init__(self, plant: AircraftPlant, face: AutopilotFace) -> None:
        self.plant, self.face = plant, face

    def set_fault(self, name: str, value: float) -> None:
        if name in LINK_PARAMS:
            self.face.set_link_param(name, value)
        else:
            self.plant.set_fault(name, value)


class Bridge:
    """Runs the fake vehicle until ``duration_s`` of sim time or ``request_stop``."""

    def __init__(
        self,
        plant: AircraftPlant,
        face: AutopilotFace,
        clock: FrameClock,
        *,
        schedule: FaultSchedule | None = None,
        truth_log: TruthLog | None = None,
        duration_s: float | None = None,
        wait_for_companion_s: float = 0.0,
    ) -> None:
        rate = clock.rate_hz
        sim_rate = 1.0 / plant.dt_s
        if rate > sim_rate * (1 + 1e-9):
            raise ValueError(f"frame rate {rate:g} Hz exceeds the integration rate {sim_rate:g} Hz")
        self.plant = plant
        self.face = face
        self.clock = clock
        self.schedule = schedule
        self.truth_log = truth_log
        self.duration_s = duration_s
        if not wait_for_companion_s >= 0.0:
            raise ValueError(f"wait_for_companion_s must be >= 0, got {wait_for_companion_s}")
        self.wait_for_companion_s = float(wait_for_companion_s)
        self.rate_hz = rate
        self.steps_per_frame = sim_rate / rate
        self._stop = False
        self.frame = 0
        self.summary = RunSummary()
        self._fault_target = _FaultTarget(plant, face)
        self._columns: list[str] | None = None
        self._faults_from = 0

    def request_stop(self) -> None:
        """End the run at the next frame boundary (safe from a signal handler)."""
        self._stop = True

    def frame_time(self, k: int) -> float:
        return k / self.rate_hz

    def _steps_for_frame(self, k: int) -> int:
        return round((k + 1) * self.steps_per_frame) - round(k * self.steps_per_frame)

    def run(self, max_frames: int | None = None) -> RunSummary:
        """Fly; returns the summary. Closes the truth log, never the face (the caller's)."""
        face, plant, clock = self.face, self.plant, self.clock
        wall0 = time.monotonic()
        state: AircraftState = plant.state()
        contact = GroundContact(state)
        face.publish(state, self.frame_time(self.frame))
        if self.wait_for_companion_s > 0.0:
            self._hold_for_companion(state)
        clock.start()
        flush_every = max(1, int(self.rate_hz))
        try:
            while not self._stop:
                if self.duration_s is not None and self.frame_time(self.frame) >= self.duration_s:
                    break
                if max_frames is not None and self.summary.frames >= max_frames:
                    break
                clock.wait_frame(face.poll, face.answered)
                if self._stop:
                    break
                t = self.frame_time(self.frame)
                if self.schedule is not None:
                    for ev in self.schedule.apply_due(self._fault_target, t):
                        self.summary.faults_applied.append(f"{ev.t_s:g}s {ev.name}={ev.value:g}")
                        face.statustext(6, f"SIM fault {ev.name}={ev.value:g}")
                controls = face.controls(state, 1.0 / self.rate_hz)
                plant.set_controls(controls)
                n = self._steps_for_frame(self.frame)
                plant.step(n)
                self.summary.integration_steps += n
                self.frame += 1
                self.summary.frames += 1
                state = plant.state()
                touchdown = contact.update(state)
                if touchdown is not None:
                    self._announce(touchdown)
                if self.truth_log is not None:
                    self.truth_log.write(*self._row(t + 1.0 / self.rate_hz, controls))
                    if self.frame % flush_every == 0:
                        self.truth_log.flush()
                face.publish(state, self.frame_time(self.frame))
                if self.summary.crash is not None:
                    break
            if self.duration_s is not None and self.frame_time(self.frame) >= self.duration_s:
                for link in face.links:  # the flight's end: what is in flight still arrives
                    link.flush(math.inf)
        finally:
            if self.truth_log is not None:
                self.truth_log.close()
            s = self.summary
            s.sim_time_s = self.frame_time(self.frame)
            s.wall_time_s = time.monotonic() - wall0
            s.counters = face.counters.as_dict()
            s.overruns = getattr(clock, "overruns", 0)
            s.lockstep_timeouts = getattr(clock, "timeouts", 0)
        return self.summary

    def _announce(self, touchdown: Touchdown) -> None:
        text = touchdown.text()
        self.summary.touchdowns.append(f"{self.frame_time(self.frame):g}s {text}")
        if touchdown.crashed:
            self.summary.crash = touchdown
        self.face.statustext(mavlink.MAV_SEVERITY_CRITICAL if touchdown.crashed
                             else mavlink.MAV_SEVERITY_INFO, text)

    def _hold_for_companion(self, state: AircraftState) -> None:
        """Hold at frame 0 until an accepted override, the wait's end or a stop request."""
        face = self.face
        t0 = time.monotonic()
        end = t0 + self.wait_for_companion_s
        answers0 = face.answers
        heard0 = face.counters.messages + face.counters.ignored

        def streams() -> list[dict[int, int]]:
            return [dict(link.intervals_us) for link in face.links]

        sent_streams = seen_streams = streams()
        last_resend = changed_at = t0
        while not self._stop:
            now = time.monotonic()
            if face.answers > answers0:
                self.summary.companion_arrived = True
                break  # face.answered(): frame 1 starts at once
            if now >= end:
                break
            since = now - last_resend
            heard = face.counters.messages + face.counters.ignored > heard0
            current = streams()
            if current != seen_streams:
                seen_streams, changed_at = current, now
            settled = changed_at + HOLD_STREAMS_QUIET_S  # when the requests' burst is over
            changed = current != sent_streams
            if since >= HOLD_IDLE_RESEND_S or (since >= HOLD_RESEND_S and not heard) or (
                    changed and now >= settled):
                last_resend = now
                sent_streams = current
                changed = False
                self._resend_frame_zero(state)
            wait = min(0.05, end - now, settled - now if changed else math.inf)
            face.poll(max(0.0, wait))
        self.summary.companion_wait_s = time.monotonic() - t0

    def _resend_frame_zero(self, state: AircraftState) -> None:
        """Everything scheduled is due again at frame 0: first all but ATTITUDE, then it."""
        face = self.face
        for link in face.links:
            for msgid in link.intervals_us:
                link.next_due_us[msgid] = _NOT_DUE_US if msgid == FRAME_MESSAGE else 0
        face.publish(state, self.frame_time(0))
        for link in face.links:
            if FRAME_MESSAGE in link.intervals_us:
                link.next_due_us[FRAME_MESSAGE] = 0
        face.publish(state, self.frame_time(0))

    def _row(self, t_s: float, controls: Controls) -> tuple[list[str], tuple, list, tuple]:
        """The truth log's columns (built once) and this frame's values in three segments: the
        frame, its time and the true state; the faults (``plant.truth()``'s keys from the first
        fault on); the mode, the armed flag, the RC overrides in force, the controls applied
        and ``crashed`` (1 in the row of the frame that crashed, the last)."""
        face = self.face
        truth = self.plant.truth()
        if self._columns is None or len(self._columns) != len(truth) + len(_ROW_TAIL) + 2:
            self._columns = ["frame", "t_s", *("sim_t_s" if k == "t_s" else k for k in truth),
                             *_ROW_TAIL]
            faults = self.plant.faults()
            self._faults_from = next((i for i, k in enumerate(truth) if k in faults), len(truth))
        values, cut = list(truth.values()), self._faults_from
        return self._columns, (self.frame, round(t_s, 6), *values[:cut]), values[cut:], (
            face.mode, int(face.armed),
            *(pwm or 0 for pwm in face.rc_overrides),
            controls.aileron, controls.elevator, controls.rudder, controls.throttle,
            int(self.summary.crash is not None))
