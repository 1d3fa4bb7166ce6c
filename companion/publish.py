"""What the companion publishes every engaged frame: NAMED_VALUE_FLOAT (names of at most 10
characters; ``PUBLISHED``) and the weight vectors as DEBUG_FLOAT_ARRAY, so that one tlog holds
the flight and the controller."""

from __future__ import annotations

import math

import numpy as np

from .core import Commands

# NAMED_VALUE_FLOAT name -> the internal it carries (documented in the README)
PUBLISHED = {
    "lat_phi_r": ("lat.x_r", 3), "lat_bet_r": ("lat.x_r", 0),
    "lat_e_phi": ("lat.e", 3), "lat_e_bet": ("lat.e", 0),
    "lat_ua_ad": ("lat.Delta_hat", 0), "lat_ur_ad": ("lat.Delta_hat", 1),
    "lat_df_a": ("lat.Delta_f", 0), "lat_df_r": ("lat.Delta_f", 1),
    "lon_Hs": ("lon.H_s", None), "lon_Ls": ("lon.L_s", None),
    "lon_Hs_r": ("lon.H_s_ref", None), "lon_Ls_r": ("lon.L_s_ref", None),
    "lon_gam_c": ("lon.gamma_cmd", None), "lon_th_c": ("lon.theta_cmd", None),
    "lon_dth_n": ("lon.delta_th_nominal", None), "lon_dth_a": ("lon.delta_th_adaptive", None),
    "lon_de_n": ("lon.delta_e_nominal", None), "lon_de_a": ("lon.delta_e_adaptive", None),
}


def publish(link, t_ms: int, internals: dict, c: Commands, latency_us: float | None) -> None:
    """One frame's internals, commands, loop latency (None: no override went out for this
    frame) and the engaged flag on ``link``."""
    for name, (key, index) in PUBLISHED.items():
        value = internals.get(key)
        if value is None:
            continue
        v = float(value if index is None else np.asarray(value).ravel()[index])
        if math.isfinite(v):
            link.named_value_float(t_ms, name, v)
    for name, v in (("lat_phi_c", c.bank_rad), ("lat_bet_c", c.sideslip_rad),
                    ("lon_V_c", c.airspeed_mps), ("lon_h_c", c.altitude_m),
                    ("loop_us", latency_us), ("engaged", 1.0)):
        if v is not None:
            link.named_value_float(t_ms, name, float(v))
    W = internals.get("lat.W_hat")
    if W is not None:
        W = np.asarray(W)
        for j in range(W.shape[1]):
            link.debug_float_array(t_ms * 1000, "lat_W", j, W[:, j].tolist())
