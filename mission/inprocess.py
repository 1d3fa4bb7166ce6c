"""Fly a scenario in one process, without MAVLink: the design check.

``JsbsimAircraft`` (trimmed at the scenario's condition) + ``companion.core.FlightController``
(built from the scenario's controller file and law) + the scenario's command schedule + its
fault schedule, one control frame per ``1 / rate_hz`` of sim time, as the lockstep bridge runs
it: at frame k the faults due are set, the controller sees the measured state at t_k and, as
the applied input, the command of the last frame (what the fake vehicle's and ArduPilot's
SERVO_OUTPUT_RAW carry: the servo command, before any actuator delay or rate limit of the
plant, through the same 1100/1500/1900 us PWM quantization as the link), its command is applied
(quantized the same way) and the plant integrates the frame's JSBSim steps (2 or 3 at 120 Hz
for 50 Hz frames, alternating as in ``plant_bridge.bridge``). Engaged from the first frame:
the supervisor's envelope is the MAVLink loop's business, not the design's.

The loop delay as the companion measures it (``companion.loop_delay``), without MAVLink: the
actuator part identified from the frames (``companion.actuator_delay``, fed the measured
state and the reported input), the link part 0 (a command is in force from the frame it
answers: on the report convention of the applied input, the fake vehicle's lockstep link over
a perfect pipe). With ``[actuators] input_delay_s = "auto"`` the applied input follows the
actuator part once it is ready, after each frame's step as in the loop, and the margin gate
(``companion.margin_gate``: the prior until the estimate is ready, then the band or the
fallback it picks) acts on that estimate before each step as in the loop; its refusals are
notes (nothing hands back in process). A delay told in the file flies the file's gains as they
are (the design checks of ``mission.design_delay``).

Returns the time series, ``mission.metrics.flight_metrics`` and the final delay estimate.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from companion.actuator_delay import ActuatorDelayEstimator
from companion.actuators import PwmRange
from companion.controller_config import ControllerConfig, load_controller
from companion.core import Commands, FlightController, Measurement
from companion.delay_estimate import DelayEstimate
from companion.margin_gate import MarginGate
from mission.metrics import flight_metrics
from mission.scenario import Scenario, load_scenario
from plant_bridge.aircraft import Controls
from plant_bridge.fault_schedule import FaultSchedule
from plant_bridge.jsbsim_aircraft import JsbsimAircraft
from plant_bridge.link_impairment import LINK_PARAMS

SURFACE_PWM = PwmRange(1100.0, 1500.0, 1900.0)
SERIES = ("t", "bank_deg", "bank_ref_deg", "sideslip_deg", "airspeed_mps", "altitude_m",
          "bank_cmd_deg", "airspeed_cmd_mps", "altitude_cmd_m", "aileron", "rudder",
          "elevator", "throttle", "p_dps", "r_dps")


@dataclass
class FlightResult:
    law: str
    series: dict[str, np.ndarray]
    metrics: dict[str, float]
    wall_s: float
    frames: int
    controller_step_s: float = 0.0  # mean wall time of one FlightController.step
    notes: list[str] = field(default_factory=list)
    delay: DelayEstimate = DelayEstimate()
    """The loop delay measured by the end of the flight (module docstring)."""
    actuator_delay_s: np.ndarray | None = None
    """The actuator part each frame, NaN while not ready."""


def _quantize_angle(v: float) -> float:
    return SURFACE_PWM.pwm_to_angle(SURFACE_PWM.angle_to_pwm(v))


def _quantize_range(v: float) -> float:
    return SURFACE_PWM.pwm_to_range(SURFACE_PWM.range_to_pwm(v))


def _quantized(c: dict[str, float]) -> dict[str, float]:
    return {"aileron": _quantize_angle(c["aileron"]), "elevator": _quantize_angle(c["elevator"]),
            "rudder": _quantize_angle(c["rudder"]), "throttle": _quantize_range(c["throttle"])}


def fly(scenario: Scenario | str | Path | None = None, *, law: str | None = None,
        config: ControllerConfig | None = None, duration_s: float | None = None,
        longitudinal: bool | None = None, seed: int = 0,
        quantize: bool = True) -> FlightResult:
    """Fly ``scenario`` (path, loaded Scenario, or None for the default) in process.

    ``law`` overrides the scenario's lateral law, ``config`` its controller file, ``duration_s``
    its length, ``longitudinal`` whether the energy controller flies throttle and elevator
    (else they stay at trim)."""
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    cfg = config if config is not None else load_controller(sc.controller_file)
    cfg = cfg.with_law(law or sc.law)
    use_lon = sc.longitudinal if longitudinal is None else longitudinal
    duration = sc.duration_s if duration_s is None else duration_s
    plant = JsbsimAircraft(sc.aircraft, airspeed_mps=sc.airspeed_mps, altitude_m=sc.altitude_m,
                           heading_deg=sc.heading_deg, seed=seed)
    notes = []
    if cfg.aircraft != sc.aircraft:
        notes.append(f"controller designed for {cfg.aircraft}, flown on {sc.aircraft}")
    controller = FlightController(cfg, longitudinal=use_lon)
    estimator = ActuatorDelayEstimator(cfg.lateral.A_p, cfg.lateral.B_p, cfg.rate_hz)
    link = [e for e in sc.faults.events if e.name in LINK_PARAMS]
    if link:
        notes.append("no link in process: " + ", ".join(sorted({e.name for e in link}))
                     + " not flown")
    faults = FaultSchedule(e for e in sc.faults.events if e.name not in LINK_PARAMS)
    initial = Commands(airspeed_mps=cfg.longitudinal.trim_airspeed_cas_mps,
                       altitude_m=cfg.longitudinal.model.altitude_m)
    rate = cfg.rate_hz
    steps_per_frame = (1.0 / plant.dt_s) / rate
    n_frames = int(round(duration * rate))
    out = {k: np.empty(n_frames) for k in SERIES}
    actuator_delay = np.full(n_frames, np.nan)
    trim = plant.trim
    commanded = {"aileron": trim.aileron, "elevator": trim.elevator, "rudder": trim.rudder,
                 "throttle": trim.throttle}
    if quantize:
        commanded = _quantized(commanded)
    gate = MarginGate(cfg, use_lon) if cfg.actuators.auto else None
    ctl_time = 0.0
    start = time.perf_counter()
    for k in range(n_frames):
        t = k / rate
        faults.apply_due(plant, t + 1e-9)
        s = plant.state()
        reported = dict(commanded)
        c = sc.commands.at(t, initial)
        m = Measurement(roll=s.roll_rad, pitch=s.pitch_rad, p=s.p_rps, q=s.q_rps, r=s.r_rps,
                        airspeed=s.airspeed_mps, altitude=s.alt_msl_m, climb=s.climb_mps,
                        alpha=s.alpha_rad, beta=s.beta_rad, applied=reported)
        if gate is not None:  # as if disengaged, so that a refusal is said: nothing hands back
            gate.update(_estimate(estimator), controller, False,
                        lambda text, t=t: notes.append(f"{t:.2f} s: {text}"))
        t0 = time.perf_counter()
        u = controller.step(m, c)
        ctl_time += time.perf_counter() - t0
        estimator.add(t, np.array([s.beta_rad, s.p_rps, s.r_rps, s.roll_rad]),
                      np.array([reported["aileron"], reported["rudder"]]))
        if estimator.ready:
            actuator_delay[k] = estimator.estimate_s
            if cfg.actuators.auto:
                controller.applied_delay.set_delay(estimator.estimate_s)
        if not use_lon:
            u = {**u, "elevator": trim.elevator, "throttle": trim.throttle}
        if quantize:
            u = _quantized(u)
        plant.set_controls(Controls(aileron=u["aileron"], elevator=u["elevator"],
                                    rudder=u["rudder"], throttle=u["throttle"]))
        commanded = {name: u[name] for name in ("aileron", "elevator", "rudder", "throttle")}
        x_r = controller.lateral.internals().get("x_r")  # the law flying (the prior: nominal)
        row = out
        row["t"][k] = t
        row["bank_deg"][k] = math.degrees(s.roll_rad)
        row["bank_ref_deg"][k] = math.degrees(x_r[3]) if x_r is not None else math.nan
        row["sideslip_deg"][k] = math.degrees(s.beta_rad)
        row["airspeed_mps"][k] = s.airspeed_mps
        row["altitude_m"][k] = s.alt_msl_m
        row["bank_cmd_deg"][k] = math.degrees(c.bank_rad)
        row["airspeed_cmd_mps"][k] = c.airspeed_mps
        row["altitude_cmd_m"][k] = c.altitude_m
        for name in ("aileron", "rudder", "elevator", "throttle"):
            row[name][k] = reported[name]
        row["p_dps"][k] = math.degrees(s.p_rps)
        row["r_dps"][k] = math.degrees(s.r_rps)
        plant.step(round((k + 1) * steps_per_frame) - round(k * steps_per_frame))
    wall = time.perf_counter() - start
    metrics = flight_metrics(out["t"], out["bank_deg"], out["bank_ref_deg"], out["sideslip_deg"],
                             out["airspeed_mps"], out["altitude_m"], np.ones(n_frames, bool),
                             sc.fault_t_s, sc.airspeed_step, sc.altitude_step)
    return FlightResult(cfg.lateral.law, out, metrics, wall, n_frames,
                        ctl_time / max(n_frames, 1), notes, _estimate(estimator), actuator_delay)


def _estimate(estimator: ActuatorDelayEstimator) -> DelayEstimate:
    """The loop delay in process: the link part 0 (module docstring)."""
    return DelayEstimate(link_s=0.0, actuator_s=estimator.estimate_s,
                         confidence=estimator.confidence, ready=estimator.ready)


__all__ = ["FlightResult", "fly", "SERIES"]
