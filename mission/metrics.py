"""Flight metrics, from time series of a flight (shared by ``mission fly``, design checks,
reviews and campaigns).

- ``bank_rms_before_deg`` / ``bank_rms_after_deg``: RMS of bank minus the reference model's bank
  (the law's own x_r, what the thesis tracks) while engaged, before and after the fault time;
- ``sideslip_peak_deg``: the largest |sideslip| while engaged;
- ``alt_excursion_m``: the largest |altitude - altitude at the window start| during the
  airspeed-only step window (altitude should not move when only airspeed is commanded);
- ``airspeed_excursion_mps``: the largest |airspeed - airspeed at the window start| during the
  altitude-only step window.
"""

from __future__ import annotations

import math

import numpy as np


def _window(t: np.ndarray, lo: float, hi: float, mask: np.ndarray | None) -> np.ndarray:
    sel = (t >= lo) & (t < hi)
    return sel if mask is None else sel & mask


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else math.nan


def flight_metrics(t: np.ndarray, bank_deg: np.ndarray, bank_ref_deg: np.ndarray,
                   sideslip_deg: np.ndarray, airspeed_mps: np.ndarray, altitude_m: np.ndarray,
                   engaged: np.ndarray, fault_t_s: float, airspeed_step: tuple[float, float],
                   altitude_step: tuple[float, float], settle_s: float = 2.0) -> dict[str, float]:
    """The metrics above; NaN where a window holds no engaged sample. ``settle_s`` skips the
    first seconds after the start (the reference model starts at the measured state)."""
    t = np.asarray(t, float)
    engaged = np.asarray(engaged, bool)
    err = np.asarray(bank_deg, float) - np.asarray(bank_ref_deg, float)
    before = _window(t, t[0] + settle_s if t.size else 0.0, fault_t_s, engaged)
    after = _window(t, fault_t_s, math.inf, engaged)
    out = {"bank_rms_before_deg": rms(err[before]), "bank_rms_after_deg": rms(err[after])}
    slip = np.abs(np.asarray(sideslip_deg, float)[engaged])
    out["sideslip_peak_deg"] = float(slip.max()) if slip.size else math.nan
    for key, series, (lo, hi) in (("alt_excursion_m", altitude_m, airspeed_step),
                                  ("airspeed_excursion_mps", airspeed_mps, altitude_step)):
        s = np.asarray(series, float)
        sel = _window(t, lo, hi, engaged)
        out[key] = float(np.abs(s[sel] - s[sel][0]).max()) if sel.any() else math.nan
    return out
