"""Metrics per segment of a flight (and a whole-flight summary), from a ``FlightLog``.

- Tracking: bank and sideslip against the law's reference model (``lat_phi_r``, ``lat_bet_r``:
  what the thesis tracks) when the companion published it, else against the command (the
  companion's ``lat_phi_c`` or the autopilot's nav_roll / ATT.DesRoll; zero sideslip for an
  autopilot, which flies coordinated); airspeed and altitude against their commands. RMS and
  peaks come from ``mission.metrics.flight_metrics`` (the same numbers ``mission fly`` reports):
  bank RMS, sideslip peak and the coupling (altitude excursion while only airspeed is stepped,
  airspeed excursion while only altitude is stepped; the step windows are found in the commands:
  from a step of one to the next change of any command).
- Surfaces: normalized positions from SERVO_OUTPUT_RAW / RCOU PWM and SERVOn_MIN/TRIM/MAX/REVERSED
  (ArduPilot's ``RC_Channel::norm_input``); RMS rate (1/s) and time in saturation (within 0.5 % of
  the range of SERVOn_MIN or SERVOn_MAX).
- Oscillation: Welch spectra of surfaces and body rates (linear detrend, above 0.2 Hz so that
  manoeuvres do not count); the dominant peak of each signal is named ("aileron 1.9 Hz") and called
  an oscillation when it stands PROMINENCE times above the spectrum around it and holds at least
  PEAK_SHARE of the band's power.
- Loop: frame rate (median interval) and the slowest rate over any RATE_WINDOW_S window;
  ``loop_us`` quantiles; the loop delay estimate at the segment's end (``dly_*``: link,
  actuator, total in ms, confidence; ``companion.loop_delay``); dropped frames = engaged
  ATTITUDE frames with no control override before the next frame; gaps = ATTITUDE intervals
  above 1.5 times the median.
- Adaptation: weight norm ||W|| (DEBUG_FLOAT_ARRAY lat_W), the uncertainty estimate against its
  filtered value (lat_ua_ad vs lat_df_a, lat_ur_ad vs lat_df_r: RMS difference, correlation),
  Lambda_hat as surface effectiveness (lat_lam_a, lat_lam_r) when published.
- Truth (``--truth``): the plant's faults in force against the estimated effectiveness
  (1 - SIM_AIL_LOSS vs lat_lam_a), true against measured sideslip, bank and airspeed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from mission.metrics import flight_metrics, rms

from .flightlog import SURFACES, FlightLog, Series, ServoChannel
from .run import RunInfo
from .segments import Segment, fault_changes
from .truth import TruthLog

RATE_WINDOW_S = 2.0  # the slowest telemetry of a segment: frames in any window this long
SATURATION_BAND = 0.005  # fraction of the PWM range counted as "at the stop"
MIN_SPECTRUM_S = 4.0  # shorter segments give no spectrum (resolution would be > 0.25 Hz)
BAND_LO_HZ = 0.2
PROMINENCE = 10.0  # the peak stands 10x above the spectrum around it
PEAK_SHARE = 0.1  # and holds a tenth of the power above BAND_LO_HZ
OSCILLATION_SIGNALS = ("aileron", "elevator", "rudder", "p", "q", "r")
SIGNAL_LABEL = {"p": "roll rate", "q": "pitch rate", "r": "yaw rate"}
COMMAND_TOL = {"bank_cmd": math.radians(0.1), "beta_cmd": math.radians(0.1),
               "airspeed_cmd": 0.1, "altitude_cmd": 0.5}
LAMBDA_NAMES = {"aileron": "nv.lat_lam_a", "rudder": "nv.lat_lam_r"}
FAULT_OF_SURFACE = {"aileron": "SIM_AIL_LOSS", "rudder": "SIM_RUD_LOSS",
                    "elevator": "SIM_ELEV_LOSS"}


@dataclass
class Spectrum:
    name: str
    f_hz: np.ndarray
    psd: np.ndarray
    peak_hz: float
    share: float
    prominence: float

    @property
    def oscillating(self) -> bool:
        return self.prominence >= PROMINENCE and self.share >= PEAK_SHARE


@dataclass
class Review:
    """Everything computed for one log: JSON-ready figures plus arrays for the plots."""

    log: FlightLog
    segments: list[Segment]
    metrics: list[dict]
    flight: dict
    spectra: dict[int, list[Spectrum]] = field(default_factory=dict)
    truth: TruthLog | None = None
    run: RunInfo | None = None


def normalized(pwm: np.ndarray, ch: ServoChannel, surface: str) -> np.ndarray:
    """ArduPilot's norm: (pwm - trim)/(max - trim) above trim, /(trim - min) below; throttle
    (pwm - min)/(max - min)."""
    if surface == "throttle":
        x = (pwm - ch.min_pwm) / (ch.max_pwm - ch.min_pwm)
    else:
        up = (pwm - ch.trim_pwm) / max(ch.max_pwm - ch.trim_pwm, 1.0)
        down = (pwm - ch.trim_pwm) / max(ch.trim_pwm - ch.min_pwm, 1.0)
        x = np.where(pwm >= ch.trim_pwm, up, down)
        if ch.reversed:
            x = -x
    return x


def surface_series(log: FlightLog) -> dict[str, Series]:
    out = {}
    for surface in SURFACES:
        s, ch = log.get(f"pwm_{surface}"), log.servos.get(surface)
        if s is not None and ch is not None:
            out[surface] = Series(s.t, normalized(s.v, ch, surface))
    return out


def _f(x: float) -> float | None:
    """JSON-safe float (NaN -> None)."""
    return None if x is None or not math.isfinite(x) else round(float(x), 6)


def _in(s: Series | None, seg: Segment) -> tuple[np.ndarray, np.ndarray]:
    if s is None:
        return np.empty(0), np.empty(0)
    m = seg.mask(s.t)
    return s.t[m], s.v[m]


def _uniform(t: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, float] | None:
    if t.size < 16:
        return None
    dt = float(np.median(np.diff(t)))
    if not dt > 0 or t[-1] - t[0] < MIN_SPECTRUM_S:
        return None
    grid = np.arange(t[0], t[-1], dt)
    return np.interp(grid, t, v), 1.0 / dt


def spectrum(name: str, t: np.ndarray, v: np.ndarray) -> Spectrum | None:
    """Welch PSD and its dominant peak above BAND_LO_HZ: the highest local maximum, refined by a
    parabola through log power; its prominence (scipy's, on log10 power, as a factor) says how
    far it stands above the spectrum around it, so a manoeuvre's falling low-frequency content
    is no peak."""
    u = _uniform(t, v)
    if u is None:
        return None
    x, fs = u
    if np.ptp(x) <= 1e-9 * max(1.0, float(np.max(np.abs(x)))):
        return None  # a constant signal has no spectrum worth a line
    nper = min(x.size, max(64, int(fs * 10)))  # 0.1 Hz resolution when the segment allows
    f, p = signal.welch(x, fs=fs, nperseg=nper, detrend="linear")
    band = f >= BAND_LO_HZ
    fb, pb = f[band], p[band]
    if pb.size < 5 or not np.all(pb > 0):
        return None
    logp = np.log10(pb)
    peaks, props = signal.find_peaks(logp, prominence=0.0)
    if peaks.size == 0:
        return Spectrum(name, f, p, math.nan, 0.0, 1.0)
    j = int(np.argmax(logp[peaks]))
    k = int(peaks[j])
    a, b, c = logp[k - 1:k + 2]
    denom = a - 2 * b + c
    peak = float(fb[k]) + (0.5 * (a - c) / denom * float(fb[1] - fb[0]) if denom < 0 else 0.0)
    share = float(pb[k - 1:k + 2].sum() / pb.sum())
    return Spectrum(name, f, p, peak, share, float(10 ** props["prominences"][j]))


def command_windows(log: FlightLog) -> dict[str, list[tuple[float, float]]]:
    """Windows where only airspeed (resp. only altitude) was stepped: from the step to the next
    change of any command (or the end of the log)."""
    changes: dict[str, list[float]] = {}
    for name, tol in COMMAND_TOL.items():
        s = log.get(name)
        if s is None:
            changes[name] = []
            continue
        d = np.abs(np.diff(s.v)) > tol
        changes[name] = list(s.t[1:][d])
    every = sorted(t for ts in changes.values() for t in ts)
    out: dict[str, list[tuple[float, float]]] = {"airspeed": [], "altitude": []}
    for key, own, other in (("airspeed", "airspeed_cmd", "altitude_cmd"),
                            ("altitude", "altitude_cmd", "airspeed_cmd")):
        for tc in changes[own]:
            if any(abs(tc - to) < 1e-3 for to in changes[other]):
                continue
            later = [t for t in every if t > tc + 1e-6]
            out[key].append((tc, later[0] if later else log.t_end + 1e-6))
    return out


def _tracking(log: FlightLog, seg: Segment) -> tuple[dict, dict]:
    """Reference choices and the flight_metrics of the segment, on the attitude frames."""
    roll = log.get("roll")
    t = roll.t
    sel = seg.mask(t)
    refs = {}
    bank_ref_name = "bank_ref" if seg.engaged and log.has("bank_ref") else "bank_cmd"
    if not log.has(bank_ref_name):
        bank_ref_name = "nav_roll" if log.has("nav_roll") else ""
    slip_ref_name = "beta_ref" if seg.engaged and log.has("beta_ref") else (
        "beta_cmd" if log.has("beta_cmd") else "")
    refs["bank"] = {"bank_ref": "reference model (lat_phi_r)", "bank_cmd": "command",
                    "nav_roll": "autopilot demand", "": "none"}[bank_ref_name]
    refs["sideslip"] = {"beta_ref": "reference model (lat_bet_r)", "beta_cmd": "command",
                        "": "zero"}[slip_ref_name]
    nan = np.full(t.shape, math.nan)

    def on_frames(name: str) -> np.ndarray:
        s = log.get(name) if name else None
        return s.at(t) if s is not None else nan

    bank_ref = on_frames(bank_ref_name)
    beta = on_frames("beta")
    beta_err = beta - (on_frames(slip_ref_name) if slip_ref_name else 0.0)
    airspeed, altitude = on_frames("airspeed"), on_frames("altitude")
    windows = command_windows(log)

    def clipped(key: str) -> tuple[float, float]:
        for lo, hi in windows[key]:
            lo, hi = max(lo, seg.t0), min(hi, seg.t1)
            if hi > lo:
                return lo, hi
        return math.inf, math.inf

    ok = sel & np.isfinite(bank_ref) if bank_ref_name else sel
    m = flight_metrics(t, np.degrees(roll.v), np.degrees(bank_ref), np.degrees(beta_err),
                       airspeed, altitude, ok, math.inf, clipped("airspeed"),
                       clipped("altitude"), settle_s=0.0)
    out = {"bank_rms_deg": m["bank_rms_before_deg"],
           "bank_max_deg": float(np.nanmax(np.abs(np.degrees(roll.v - bank_ref)[ok])))
           if bank_ref_name and ok.any() else math.nan,
           "sideslip_rms_deg": rms(np.degrees(beta_err[sel & np.isfinite(beta_err)])),
           "sideslip_peak_deg": float(np.nanmax(np.abs(np.degrees(beta_err[sel]))))
           if np.isfinite(beta_err[sel]).any() else math.nan,
           "alt_excursion_m": m["alt_excursion_m"],
           "airspeed_excursion_mps": m["airspeed_excursion_mps"]}
    for key, meas, cmd in (("airspeed", airspeed, "airspeed_cmd"),
                           ("altitude", altitude, "altitude_cmd")):
        e = (meas - on_frames(cmd))[sel]
        e = e[np.isfinite(e)]
        out[f"{key}_rms_{'mps' if key == 'airspeed' else 'm'}"] = rms(e)
    return refs, out


def _surfaces(log: FlightLog, seg: Segment, surfaces: dict[str, Series]) -> dict:
    out = {}
    for name, s in surfaces.items():
        t, x = _in(s, seg)
        if t.size < 3:
            continue
        rate = np.diff(x) / np.diff(t)
        ch = log.servos[name]
        pwm = log.get(f"pwm_{name}").v[seg.mask(log.get(f"pwm_{name}").t)]
        band = SATURATION_BAND * (ch.max_pwm - ch.min_pwm)
        sat = (pwm <= ch.min_pwm + band) | (pwm >= ch.max_pwm - band)
        out[name] = {"rms_rate_per_s": _f(rms(rate[np.isfinite(rate)])),
                     "saturated_pct": _f(100.0 * float(sat.mean())),
                     "mean": _f(float(np.mean(x)))}
    return out


def _frames(log: FlightLog, seg: Segment) -> dict:
    t = log.frame_t[seg.mask(log.frame_t)]
    out: dict = {"frames": int(t.size)}
    if t.size > 2:
        dt = np.diff(t)
        nominal = float(np.median(dt))
        gaps = dt > 1.5 * nominal
        ends = np.searchsorted(t, t + RATE_WINDOW_S, side="left")
        full = t + RATE_WINDOW_S <= t[-1] + nominal
        first = np.arange(t.size)[full]
        last = ends[full] - 1  # the last frame inside each window
        span = t[last] - t[first]
        ok = span > 0
        slowest = (float(np.min((last[ok] - first[ok]) / span[ok])) if ok.any()
                   else 1.0 / nominal)
        out.update(rate_hz=_f(1.0 / nominal), min_rate_hz=_f(slowest), gaps=int(gaps.sum()),
                   missing_frames=int(np.sum(np.round(dt[gaps] / nominal) - 1)),
                   longest_gap_s=_f(float(dt.max())))
    if seg.engaged and log.frame_answered is not None:
        answered = log.frame_answered[seg.mask(log.frame_t)]
        out["dropped_frames"] = int((~answered).sum())
        out["dropped_pct"] = _f(100.0 * float((~answered).mean())) if answered.size else None
    lat = log.get("nv.loop_us")
    if lat is not None and seg.engaged:
        _, v = _in(lat, seg)
        if v.size:
            q = np.percentile(v, [50, 95, 99])
            out["loop_us"] = {"median": _f(q[0]), "p95": _f(q[1]), "p99": _f(q[2]),
                              "max": _f(float(v.max()))}
    delay = {}
    for key in ("link", "act", "tot", "conf"):  # the loop delay estimate at the segment's end
        series = log.get(f"nv.dly_{key}")
        v = _in(series, seg)[1] if series is not None else np.array([])
        v = v[np.isfinite(v)]
        if v.size:
            delay[key] = _f(round(float(v[-1]) * (1.0 if key == "conf" else 1e3), 3))
    if delay:
        out["loop_delay_ms"] = delay
    return out


def _adaptation(log: FlightLog, seg: Segment) -> dict:
    out: dict = {}
    t, w = _in(log.get("W_norm"), seg)
    if w.size:
        out["W_norm_final"] = _f(float(w[-1]))
        out["W_norm_max"] = _f(float(w.max()))
    for axis in ("a", "r"):
        ta, est = _in(log.get(f"nv.lat_u{axis}_ad"), seg)
        filt_s = log.get(f"nv.lat_df_{axis}")
        if est.size and filt_s is not None:
            filt = filt_s.at(ta)
            ok = np.isfinite(filt)
            d = est[ok] - filt[ok]
            corr = (float(np.corrcoef(est[ok], filt[ok])[0, 1])
                    if ok.sum() > 2 and np.std(est[ok]) > 0 and np.std(filt[ok]) > 0
                    else math.nan)
            out[f"uncertainty_{axis}"] = {"rms_estimate": _f(rms(est[ok])),
                                          "rms_filtered": _f(rms(filt[ok])),
                                          "rms_difference": _f(rms(d)),
                                          "correlation": _f(corr)}
    for surface, name in LAMBDA_NAMES.items():
        t, lam = _in(log.get(name), seg)
        if lam.size:
            tail = lam[t >= t[0] + 0.8 * (t[-1] - t[0])]  # the last fifth: after convergence
            value = float(np.mean(tail))
            out[f"effectiveness_{surface}"] = _f(value)
            out.setdefault("effectiveness_text", []).append(f"{surface} at {100 * value:.0f}%")
    return out


def _truth(log: FlightLog, seg: Segment, truth: TruthLog, adaptation: dict) -> dict:
    out: dict = {}
    for key, meas, col, scale in (("sideslip", "beta", "beta_rad", math.degrees(1)),
                                  ("bank", "roll", "roll_rad", math.degrees(1)),
                                  ("airspeed", "airspeed", "airspeed_cas_mps", 1.0)):
        s, tr = log.get(meas), truth.get(col)
        if s is None or tr is None:
            continue
        t, v = _in(s, seg)
        inside = (t >= tr.t[0]) & (t <= tr.t[-1])
        if inside.sum() < 2:
            continue
        true = np.interp(t[inside], tr.t, tr.v)
        unit = "mps" if key == "airspeed" else "deg"
        out[f"{key}_measured_minus_true_rms_{unit}"] = _f(scale * rms(v[inside] - true))
    in_force = truth.faults_at(seg.t1 - 1e-6)
    out["faults_in_force"] = {k: _f(v) for k, v in in_force.items()}
    for surface, fault in FAULT_OF_SURFACE.items():
        true_eff = 1.0 - in_force.get(fault, 0.0)
        out[f"true_effectiveness_{surface}"] = _f(true_eff)
        est = adaptation.get(f"effectiveness_{surface}")
        if est is not None:
            out[f"effectiveness_error_{surface}"] = _f(est - true_eff)
    return out


def _oscillation(log: FlightLog, seg: Segment, surfaces: dict[str, Series]
                 ) -> tuple[dict, list[Spectrum]]:
    spectra = []
    for name in OSCILLATION_SIGNALS:
        s = surfaces.get(name) if name in SURFACES else log.get(name)
        t, v = _in(s, seg)
        sp = spectrum(name, t, v) if t.size else None
        if sp is not None:
            spectra.append(sp)
    summary = {sp.name: {"peak_hz": _f(sp.peak_hz), "share": _f(sp.share),
                         "prominence": _f(min(sp.prominence, 1e9)),
                         "oscillating": sp.oscillating} for sp in spectra}
    named = [f"{SIGNAL_LABEL.get(sp.name, sp.name)} {sp.peak_hz:.1f} Hz" for sp in spectra
             if sp.oscillating]
    return {"signals": summary, "named_peaks": named}, spectra


def review(log: FlightLog, segments: list[Segment], truth: TruthLog | None = None,
           run: RunInfo | None = None) -> Review:
    """Metrics for every segment and the flight summary (see the module docstring)."""
    surfaces = surface_series(log)
    rows, spectra = [], {}
    for seg in segments:
        refs, tracking = _tracking(log, seg)
        osc, spectra[seg.index] = _oscillation(log, seg, surfaces)
        row = {"index": seg.index, "t0_s": _f(seg.t0), "t1_s": _f(seg.t1),
               "duration_s": _f(seg.duration_s), "mode": seg.mode, "armed": seg.armed,
               "engaged": seg.engaged, "label": seg.label, "start": seg.start_reason,
               "faults": seg.faults, "reference": refs,
               "tracking": {k: _f(v) for k, v in tracking.items()},
               "surfaces": _surfaces(log, seg, surfaces), "oscillation": osc,
               "frames": _frames(log, seg)}
        adaptive = _adaptation(log, seg) if seg.engaged else {}
        if adaptive:
            row["adaptation"] = adaptive
        if truth is not None:
            row["truth"] = _truth(log, seg, truth, adaptive)
        rows.append(row)
    run = run or RunInfo(log.path.name)
    return Review(log, segments, rows, flight_summary(log, segments, run, truth), spectra,
                  truth, run)


def fault_onset(log: FlightLog, run: RunInfo, truth: TruthLog | None) -> float:
    """The fault time the flight is judged on: the run's scenario, else the first non-zero
    fault of the plant's truth log, else the plant's first "SIM fault" text (inf: none)."""
    if run.fault_t_s is not None:
        return run.fault_t_s
    if truth is not None:
        onsets = [float(s.t[np.flatnonzero(s.v != 0.0)[0]]) for s in truth.faults.values()
                  if np.any(s.v != 0.0)]
        if onsets:
            return min(onsets)
    faults = fault_changes(log)
    return faults[0][0] if faults else math.inf


def _as_mission_fly(log: FlightLog, fault_t: float, airspeed_step: tuple[float, float],
                    altitude_step: tuple[float, float]) -> dict[str, float] | None:
    """``mission fly``'s own reading of a companion tlog (``mission.fly.read_tlog``) through
    ``flight_metrics``: None for a log that is not one (no companion reference bank)."""
    if log.kind != "tlog" or not log.has("nv.lat_phi_r"):
        return None
    from mission.fly import FlyError, read_tlog

    try:
        rec = read_tlog(log.path, vehicle_sysid=log.sysid or 1)
    except (FlyError, IndexError):  # IndexError: mission.fly on a tlog cut inside a header
        return None
    if rec.t_s.size == 0:
        return None
    return flight_metrics(rec.t_s, rec.bank_deg, rec.bank_ref_deg, rec.sideslip_deg,
                          rec.airspeed_mps, rec.altitude_m, rec.engaged, fault_t,
                          airspeed_step, altitude_step)


def flight_summary(log: FlightLog, segments: list[Segment], run: RunInfo,
                   truth: TruthLog | None = None) -> dict:
    """``mission.metrics.flight_metrics`` over the engaged frames. A companion tlog is read
    as ``mission fly`` reads it; the fault time from ``fault_onset``; the step windows from
    the run's scenario, else found in the commands (NaN where the log has none)."""
    roll = log.get("roll")
    t = roll.t
    engaged = np.zeros(t.shape, bool)
    for seg in segments:
        if seg.engaged:
            engaged |= seg.mask(t)
    fault_t = fault_onset(log, run, truth)
    windows = command_windows(log)
    none = (math.inf, math.inf)
    airspeed_step = run.airspeed_step or (windows["airspeed"][0] if windows["airspeed"]
                                          else none)
    altitude_step = run.altitude_step or (windows["altitude"][0] if windows["altitude"]
                                          else none)
    m = _as_mission_fly(log, fault_t, airspeed_step, altitude_step)
    source = "mission fly's tlog reading"
    if m is None:
        source = "the review's series"
        nan = np.full(t.shape, math.nan)

        def on_frames(name: str) -> np.ndarray:
            s = log.get(name)
            return s.at(t) if s is not None else nan

        ref_name = next((n for n in ("bank_ref", "bank_cmd", "nav_roll") if log.has(n)), "")
        ref = on_frames(ref_name) if ref_name else nan
        m = flight_metrics(t, np.degrees(roll.v), np.degrees(ref),
                           np.degrees(on_frames("beta")), on_frames("airspeed"),
                           on_frames("altitude"), engaged & np.isfinite(ref), fault_t,
                           airspeed_step, altitude_step)
    out = {k: _f(v) for k, v in m.items()}
    out.update(duration_s=_f(log.t_end - log.t_start), engaged_s=_f(
        sum(s.duration_s for s in segments if s.engaged)),
        fault_t_s=_f(fault_t),
        airspeed_step=[list(airspeed_step)] if math.isfinite(airspeed_step[0]) else [],
        altitude_step=[list(altitude_step)] if math.isfinite(altitude_step[0]) else [],
        windows_from="scenario " + run.scenario if run.airspeed_step else "the commands",
        metrics_from=source)
    return out
