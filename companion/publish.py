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
_ENTRIES = tuple((name.encode(), key, index) for name, (key, index) in PUBLISHED.items())
_BY_KEY = tuple((key, tuple((name, index) for name, k, index in _ENTRIES if k == key))
                for key in dict.fromkeys(key for _, key, _ in _ENTRIES))
"""The entries grouped by internal, each read once (an internal's entries are adjacent)."""
assert [e for _, entries in _BY_KEY for e in entries] == [(n, i) for n, _, i in _ENTRIES]
_COMMANDS = tuple(name.encode() for name in ("lat_phi_c", "lat_bet_c", "lon_V_c", "lon_h_c"))
_LOOP_US, _ARRIVAL_US, _ENGAGED, _WEIGHTS = b"loop_us", b"loop_us_ar", b"engaged", b"lat_W"
assert all(len(name) <= 10 for name, _, _ in _ENTRIES), "NAMED_VALUE_FLOAT names: 10 bytes"


def publish(link, t_ms: int, internals: dict, c: Commands, latency_us: float | None,
            arrival_us: float | None = None) -> None:
    """One frame's internals, commands, loop latency (``loop_us``: from the ATTITUDE's read;
    None: no override went out for this frame), the same from its datagram's arrival
    (``loop_us_ar``: None where the link has no kernel stamp) and the engaged flag on
    ``link``, in one write (non-finite internals are left out)."""
    named = []
    isfinite = math.isfinite
    for key, entries in _BY_KEY:
        value = internals.get(key)
        if value is None:
            continue
        if entries[0][1] is None:
            flat = None
        elif type(value) is np.ndarray and value.ndim == 1:
            flat = value.tolist()
        else:
            flat = np.ravel(value).tolist()
        for name, index in entries:
            v = float(value if index is None else flat[index])
            if isfinite(v):
                named.append((name, v))
    named += zip(_COMMANDS, (float(c.bank_rad), float(c.sideslip_rad), float(c.airspeed_mps),
                             float(c.altitude_m)), strict=True)
    if latency_us is not None:
        named.append((_LOOP_US, float(latency_us)))
    if arrival_us is not None:
        named.append((_ARRIVAL_US, float(arrival_us)))
    named.append((_ENGAGED, 1.0))
    W = internals.get("lat.W_hat")
    arrays = [] if W is None else [(_WEIGHTS, j, column.tolist())
                                   for j, column in enumerate(np.asarray(W).T)]
    link.internals(t_ms, named, arrays)
