"""The chapter 6 controller compiled: ``energy_step`` is one ``AdaptiveEnergyController.step``
with the optimal-control-modification elements (``OptimalControlModification``, Eq 6.8 and
6.19, throttle channel only): throttle-hold detection, the command shaper and the energies
(Eq 6.14), the outer loop (Eq 6.17-6.19) with its frozen integrator, the throttle clip and
speed priority, the flight-path PI (6.3.2), the pitch SAS (Eq 6.4, 6.8) and the elevator clip,
each in the reference's order (the decisions are in those classes' docstrings).

``CompiledEnergy`` copies the constants from a reference ``AdaptiveEnergyController`` of the
same model and parameters; the internals are its ``internals()`` names.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..energy.longitudinal import (
    HOLD_TOLERANCE,
    LIMIT_TOLERANCE,
    AdaptiveEnergyController,
    LongitudinalInputs,
    LongitudinalOutputs,
)
from ..validation import NonFiniteError
from .layout import Layout, seg

DEBUG = ("H_s", "L_s", "H_s_cmd", "L_s_cmd", "airspeed_cmd_shaped", "altitude_cmd_shaped",
         "H_s_ref", "L_s_ref", "gamma", "gamma_cmd", "theta_cmd", "theta_ref",
         "delta_th_nominal", "delta_th_adaptive", "dgamma_nominal", "dgamma_adaptive",
         "delta_e_nominal", "delta_e_adaptive", "throttle_saturated", "elevator_saturated",
         "theta_cmd_saturated", "z_frozen", "speed_priority")
ARRAYS = {"e_out": "e_out", "z": "z", "e_inner": "e_inner", "W_inner": "W_inner",
          "Theta_outer": "W_outer"}
# state: what the reference keeps between steps, the outputs, the debug record, scratch
(FLAGS, SHAPED, XR_OUT, Z, RPREV_OUT, E_OUT, SIGMA_PREV, W_OUTER, FP, XR_IN, RPREV_IN,
 PHI_PREV, E_INNER, W_INNER, CTL, OUT, DBG, SIGMA, PHI, TMP, R_SCR) = range(21)
N_STATE = 21
STATE = Layout([("flags", 1), ("shaped", 2), ("x_r_out", 2), ("z", 2), ("r_prev_out", 2),
                ("e_out", 2), ("sigma_prev", 6), ("W_outer", 6), ("fp", 3), ("x_r_in", 3),
                ("r_prev_in", 2), ("phi_prev", 6), ("e_inner", 3), ("W_inner", 6),
                ("ctl", 4), ("out", 6), ("debug", len(DEBUG)), ("sigma", 6), ("phi", 6),
                ("tmp", 6), ("r_scratch", 6)])
# constants
(SC, AD_OUT, BD_OUT, KX_OUT, KR_OUT, KIZ, GAMMA_OUT, PB_OUT, K_SP, AD_IN, BD_IN, GAMMA_IN,
 PB_IN) = range(13)
PARAMS = Layout([("scalars", 40), ("Ad_out", 4), ("Bd_out", 4), ("K_x_out", 4),
                 ("K_r_out", 4), ("K_iz", 4), ("Gamma_out", 36), ("PB_out", 2), ("K_sp", 3),
                 ("Ad_in", 9), ("Bd_in", 6), ("Gamma_in", 36), ("PB_in", 3)])
SCALAR_NAMES = ("u0", "theta0", "alpha0", "th_trim", "el_trim", "V0", "g", "k_th",
                "gamma0", "H_0", "L_0", "E", "omega_L", "dth_min", "dth_max", "de_min",
                "de_max", "gmax", "theta_min", "theta_max", "dv_up", "dv_down", "dh_up",
                "dh_down", "dt", "adapt_outer", "adapt_inner", "M_out", "nu_out", "bound_out",
                "K_p", "K_i", "k_r", "M_in", "nu_in", "bound_in")


@njit(cache=True)
def _ocm_update(W, phi, e, Gamma, PB, n_e, M, nu, bound, dt, G_phi, R):
    """``OptimalControlModification.update`` of a single-input element (freeze outside):
    the gradient step explicit, the damping implicit in closed form. False if W is not
    finite."""
    s = phi.size
    v = 0.0
    for k in range(n_e):
        v += e[k] * PB[k]
    for i in range(s):
        acc = 0.0
        for k in range(s):
            acc += Gamma[i * s + k] * phi[k]
        G_phi[i] = acc
    for i in range(s):
        R[i] = W[i] - dt * (G_phi[i] * v)
    kappa = 0.0
    for i in range(s):
        kappa += phi[i] * ((dt * nu) * G_phi[i])
    pR = 0.0
    for i in range(s):
        pR += phi[i] * R[i]
    yM = pR * (M / (1.0 - kappa * M))
    norm2 = 0.0
    for i in range(s):
        W[i] = R[i] + ((dt * nu) * G_phi[i]) * yM
        norm2 += W[i] * W[i]
    norm = math.sqrt(norm2)
    if norm > bound:
        for i in range(s):
            W[i] *= bound / norm
    return np.isfinite(norm)


@njit(cache=True)
def _clip(value, lo, hi):
    """``clip_flagged``: the value in [lo, hi] and the limit hit (+1, -1, 0)."""
    if value > hi:
        return hi, 1.0
    if value < lo:
        return lo, -1.0
    return value, 0.0


@njit(cache=True)
def energy_step(V, h, climb, pitch, q, alpha, throttle_applied, elevator_applied, V_cmd,
                h_cmd, vec, par, idx):
    """One ``AdaptiveEnergyController.step`` (absolute inputs, true airspeeds); the outputs
    in ``out`` = [throttle, elevator, throttle, elevator, theta_cmd and gamma_cmd
    saturations]. Returns 0, or 1 if an element's weights are not finite."""
    off, poff = idx[:N_STATE + 1], idx[N_STATE + 1:]
    c = seg(par, poff, SC)
    (u0, theta0, alpha0, th_trim, el_trim, V0, g, k_th, gamma0, H_0, L_0, E, omega_L,
     dth_min, dth_max, de_min, de_max, gmax, theta_min, theta_max, dv_up, dv_down, dh_up,
     dh_down, dt, adapt_outer, adapt_inner, M_out, nu_out, bound_out, K_p, K_i, k_r, M_in,
     nu_in, bound_in) = (c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7], c[8], c[9], c[10],
                         c[11], c[12], c[13], c[14], c[15], c[16], c[17], c[18], c[19], c[20],
                         c[21], c[22], c[23], c[24], c[25], c[26], c[27], c[28], c[29], c[30],
                         c[31], c[32], c[33], c[34], c[35])
    flags, shaped, ctl = seg(vec, off, FLAGS), seg(vec, off, SHAPED), seg(vec, off, CTL)
    dbg, tmp, R = seg(vec, off, DBG), seg(vec, off, TMP), seg(vec, off, R_SCR)
    started = flags[0] != 0.0
    xb0 = V * math.cos(alpha) - u0
    xb2 = pitch - theta0
    x_sp0 = alpha - alpha0
    th_applied = throttle_applied - th_trim
    de_applied = elevator_applied - el_trim
    # throttle-hold detection (``detect_throttle_hold``)
    last_th = ctl[3]
    held = 0.0
    if th_applied < last_th - HOLD_TOLERANCE:
        held = 1.0
    elif th_applied > last_th + HOLD_TOLERANCE:
        held = -1.0
    hold_sat = float(int(ctl[0]))
    if th_applied >= dth_max - LIMIT_TOLERANCE or held > 0:
        hold_sat = 1.0
    elif th_applied <= dth_min + LIMIT_TOLERANCE or held < 0:
        hold_sat = -1.0
    sat0, sat1 = hold_sat, ctl[1]
    # energies (Eq 6.14) of the state and of the shaped command (``CommandShaper``)
    kinetic = V * V / (2.0 * g)
    H_s, L_s = kinetic + h, kinetic - h
    if not started:
        shaped[0], shaped[1] = V, h
    shaped[0] += min(max(V_cmd - shaped[0], -dv_down), dv_up)
    shaped[1] += min(max(h_cmd - shaped[1], -dh_down), dh_up)
    V_c, h_c = shaped[0], shaped[1]
    kinetic_c = V_c * V_c / (2.0 * g)
    H_c, L_c = kinetic_c + h_c, kinetic_c - h_c
    # the outer loop (``EnergyLoop.step``, Eq 6.17-6.19)
    x_out0, x_out1 = H_s - H_0, L_s - L_0
    r_out0, r_out1 = H_c - H_0, L_c - L_0
    x_r, z, r_prev = seg(vec, off, XR_OUT), seg(vec, off, Z), seg(vec, off, RPREV_OUT)
    e_out, sigma_prev, W_out = seg(vec, off, E_OUT), seg(vec, off, SIGMA_PREV), \
        seg(vec, off, W_OUTER)
    Kiz = seg(par, poff, KIZ)
    if not started:
        x_r[0], x_r[1] = x_out0, x_out1
    else:
        dz0, dz1 = dt * e_out[0], dt * e_out[1]
        du0 = Kiz[0] * dz0 + Kiz[1] * dz1
        du1 = Kiz[2] * dz0 + Kiz[3] * dz1
        z_frozen = sat0 * du0 > 0.0 or sat1 * du1 > 0.0
        dbg[21] = 1.0 if z_frozen else 0.0
        if not z_frozen:
            z[0], z[1] = z[0] + dz0, z[1] + dz1
        if adapt_outer != 0.0 and sat0 == 0.0 and sat1 == 0.0:
            if not _ocm_update(W_out, sigma_prev, e_out, seg(par, poff, GAMMA_OUT),
                               seg(par, poff, PB_OUT), 2, M_out, nu_out, bound_out, dt, tmp,
                               R):
                return 1
        Ad, Bd = seg(par, poff, AD_OUT), seg(par, poff, BD_OUT)
        n0 = (Ad[0] * x_r[0] + Ad[1] * x_r[1]) + (Bd[0] * r_prev[0] + Bd[1] * r_prev[1])
        n1 = (Ad[2] * x_r[0] + Ad[3] * x_r[1]) + (Bd[2] * r_prev[0] + Bd[3] * r_prev[1])
        x_r[0], x_r[1] = n0, n1
    r_prev[0], r_prev[1] = r_out0, r_out1
    e_out[0], e_out[1] = x_r[0] - x_out0, x_r[1] - x_out1
    sigma = seg(vec, off, SIGMA)
    sigma[0], sigma[1], sigma[2], sigma[3], sigma[4], sigma[5] = (
        1.0, q, x_out0 / E, x_out1 / E, r_out0 / E, r_out1 / E)
    sigma_prev[:] = sigma
    Kx, Kr = seg(par, poff, KX_OUT), seg(par, poff, KR_OUT)
    u_nom0 = (-(Kx[0] * x_out0 + Kx[1] * x_out1) + (Kr[0] * r_out0 + Kr[1] * r_out1)) \
        + (Kiz[0] * z[0] + Kiz[1] * z[1])
    u_nom1 = (-(Kx[2] * x_out0 + Kx[3] * x_out1) + (Kr[2] * r_out0 + Kr[3] * r_out1)) \
        + (Kiz[2] * z[0] + Kiz[3] * z[1])
    u_ad0 = 0.0
    if adapt_outer != 0.0:
        acc = 0.0
        for i in range(6):
            acc += W_out[i] * sigma[i]
        u_ad0 = -acc
    u_out0, u_out1 = u_nom0 + u_ad0, u_nom1 + 0.0
    # throttle clip and speed priority (``speed_priority``)
    delta_th, th_sat = _clip(u_out0, dth_min, dth_max)
    dgamma = u_out1
    direction = held if u_out0 * held > 0 else th_sat
    limited = 0.0
    if direction != 0.0:
        available = th_applied if held != 0.0 else delta_th
        dgamma_speed = k_th * available - omega_L * (V_c - V) / g
        new = min(dgamma, dgamma_speed) if direction > 0 else max(dgamma, dgamma_speed)
        limited = 1.0 if new != dgamma else 0.0
        dgamma = new
    # the flight-path PI (``FlightPathPI``, 6.3.2)
    dgamma, gamma_sat = _clip(dgamma, -gmax - gamma0, gmax - gamma0)
    gamma_cmd = gamma0 + dgamma
    gamma = math.asin(max(-1.0, min(1.0, climb / V)))
    err = gamma_cmd - gamma
    fp = seg(vec, off, FP)  # integral, saturated, err_prev
    if started:
        pushes_out = (fp[1] > 0 and fp[2] > 0) or (fp[1] < 0 and fp[2] < 0)
        if not pushes_out:
            fp[0] += K_i * dt * fp[2]
    fp[2] = err
    raw = K_p * err + fp[0]
    theta_cmd = min(max(raw, theta_min), theta_max)
    fp[1] = 1.0 if raw > theta_max else (-1.0 if raw < theta_min else 0.0)
    ctl[0], ctl[1] = th_sat, gamma_sat if gamma_sat != 0.0 else fp[1]
    # the pitch SAS (``PitchSAS.step``, Eq 6.4 + 6.8)
    seen = de_applied >= de_max - LIMIT_TOLERANCE or de_applied <= de_min + LIMIT_TOLERANCE
    frozen = adapt_inner == 0.0 or ctl[2] != 0.0 or seen
    K_sp = seg(par, poff, K_SP)
    nominal = -(K_sp[0] * x_sp0 + K_sp[1] * xb2 + K_sp[2] * q) + k_r * theta_cmd
    xr_in, rprev_in = seg(vec, off, XR_IN), seg(vec, off, RPREV_IN)
    phi_prev, e_in, W_in = seg(vec, off, PHI_PREV), seg(vec, off, E_INNER), \
        seg(vec, off, W_INNER)
    if not started:
        xr_in[0], xr_in[1], xr_in[2] = x_sp0, xb2, q
    else:
        if not frozen and not _ocm_update(W_in, phi_prev, e_in, seg(par, poff, GAMMA_IN),
                                          seg(par, poff, PB_IN), 3, M_in, nu_in, bound_in,
                                          dt, tmp, R):
            return 1
        Ad, Bd = seg(par, poff, AD_IN), seg(par, poff, BD_IN)
        for i in range(3):
            tmp[i] = (Ad[3 * i] * xr_in[0] + Ad[3 * i + 1] * xr_in[1]
                      + Ad[3 * i + 2] * xr_in[2]) + (Bd[2 * i] * rprev_in[0]
                                                     + Bd[2 * i + 1] * rprev_in[1])
        xr_in[0], xr_in[1], xr_in[2] = tmp[0], tmp[1], tmp[2]
    rprev_in[0], rprev_in[1] = th_applied, theta_cmd
    phi = seg(vec, off, PHI)
    phi[0], phi[1], phi[2], phi[3], phi[4], phi[5] = (1.0, xb0 / V0, x_sp0, xb2, q,
                                                      x_sp0 * x_sp0)
    phi_prev[:] = phi
    e_in[0], e_in[1], e_in[2] = xr_in[0] - x_sp0, xr_in[1] - xb2, xr_in[2] - q
    adaptive = 0.0
    if adapt_inner != 0.0:
        acc = 0.0
        for i in range(6):
            acc += W_in[i] * phi[i]
        adaptive = -acc
    delta_e, e_sat = _clip(nominal + adaptive, de_min, de_max)
    ctl[2], ctl[3] = (1.0 if e_sat != 0.0 else 0.0), delta_th
    flags[0] = 1.0
    out = seg(vec, off, OUT)
    out[0], out[1], out[2], out[3], out[4], out[5] = (th_trim + delta_th, el_trim + delta_e,
                                                      th_sat, e_sat, fp[1], gamma_sat)
    (dbg[0], dbg[1], dbg[2], dbg[3], dbg[4], dbg[5], dbg[6], dbg[7], dbg[8], dbg[9],
     dbg[10], dbg[11], dbg[12], dbg[13], dbg[14], dbg[15], dbg[16], dbg[17], dbg[18],
     dbg[19], dbg[20], dbg[22]) = (
        H_s, L_s, H_c, L_c, V_c, h_c, x_r[0] + H_0, x_r[1] + L_0, gamma, gamma_cmd,
        theta0 + theta_cmd, theta0 + xr_in[1], u_nom0, u_ad0, u_nom1, 0.0, nominal,
        adaptive, th_sat, e_sat, fp[1], limited)
    return 0


def supported(ctrl: AdaptiveEnergyController) -> bool:
    """The kernel covers the OCM elements with the outer one on the throttle only."""
    return (ctrl.sas.ir_mrac is None and ctrl.energy.channels == [0]
            and ctrl.sas.ocm.W_hat.shape == (6, 1) and ctrl.energy.ocm.W_hat.shape == (6, 1))


class CompiledEnergy:
    """``AdaptiveEnergyController.step`` of ``ctrl`` (a fresh reference controller, which
    gives the constants) on ``energy_step``."""

    def __init__(self, ctrl: AdaptiveEnergyController) -> None:
        if not supported(ctrl):
            raise ValueError("the compiled energy controller needs OCM elements with the "
                             "outer one on the throttle only")
        m, lim, p = ctrl.model, ctrl.model.limits, ctrl.params
        o, s, sh, fp = ctrl.outer_design, ctrl.sas, ctrl.shaper, ctrl.flight_path
        values = dict(u0=m.u0, theta0=m.theta_rad, alpha0=m.alpha_rad,
                      th_trim=m.throttle_trim, el_trim=m.elevator_trim, V0=m.airspeed_mps,
                      g=m.g, k_th=m.k_th, gamma0=m.gamma_rad, H_0=o.H_0, L_0=o.L_0,
                      E=o.energy_scale_m, omega_L=o.omega_L, dth_min=lim.delta_th_min,
                      dth_max=lim.delta_th_max, de_min=lim.delta_e_min, de_max=lim.delta_e_max,
                      gmax=lim.gamma_cmd_max_rad, theta_min=fp.theta_min,
                      theta_max=fp.theta_max, dv_up=sh.dv_up, dv_down=sh.dv_down,
                      dh_up=sh.dh_up, dh_down=sh.dh_down, dt=p.dt,
                      adapt_outer=float(p.switches.outer_adaptation),
                      adapt_inner=float(p.switches.inner_adaptation),
                      M_out=ctrl.energy.ocm._M_scalar, nu_out=ctrl.energy.ocm.nu,
                      bound_out=ctrl.energy.ocm.bound, K_p=fp.gains.K_p, K_i=fp.gains.K_i,
                      k_r=s.design.k_r, M_in=s.ocm._M_scalar, nu_in=s.ocm.nu,
                      bound_in=s.ocm.bound)
        scalars = np.zeros(PARAMS.shapes["scalars"])
        scalars[:len(SCALAR_NAMES)] = [values[name] for name in SCALAR_NAMES]
        self.par = PARAMS.buffer()
        PARAMS.pack(self.par, {
            "scalars": scalars, "Ad_out": ctrl.energy.reference.Ad,
            "Bd_out": ctrl.energy.reference.Bd, "K_x_out": o.K_x, "K_r_out": o.K_r,
            "K_iz": o.K_iz, "Gamma_out": ctrl.energy.ocm.Gamma, "PB_out": ctrl.energy.ocm.PB,
            "K_sp": s.design.K_sp, "Ad_in": s.reference.Ad, "Bd_in": s.reference.Bd,
            "Gamma_in": s.ocm.Gamma, "PB_in": s.ocm.PB})
        self.state = STATE.buffer()
        self.idx = np.concatenate([STATE.offsets, PARAMS.offsets]).astype(np.int64)
        self.views = STATE.views(self.state)
        self._names: dict[str, tuple] = {}
        state = self.state.copy()
        for _ in range(2):  # compile (or load from the cache) and warm, on a scratch copy
            energy_step(m.airspeed_mps, m.altitude_m, 0.0, m.theta_rad, 0.0, m.alpha_rad,
                        m.throttle_trim, m.elevator_trim, m.airspeed_mps, m.altitude_m,
                        state, self.par, self.idx)

    def step_values(self, airspeed: float, altitude: float, climb: float, pitch: float,
                    q: float, alpha: float, throttle_applied: float, elevator_applied: float,
                    airspeed_cmd: float, altitude_cmd: float) -> tuple[float, float]:
        """One step on numbers (true airspeeds, positive): (throttle, elevator)."""
        if energy_step(airspeed, altitude, climb, pitch, q, alpha, throttle_applied,
                       elevator_applied, airspeed_cmd, altitude_cmd, self.state, self.par,
                       self.idx):
            raise NonFiniteError("adaptive weights of the energy controller are not finite")
        out = self.views["out"]
        return float(out[0]), float(out[1])

    def step(self, inputs: LongitudinalInputs) -> LongitudinalOutputs:
        """``AdaptiveEnergyController.step``."""
        inputs.check()
        self.step_values(inputs.airspeed_mps, inputs.altitude_m, inputs.climb_mps,
                         inputs.pitch_rad, inputs.pitch_rate_rps, inputs.alpha_rad,
                         inputs.throttle_applied, inputs.elevator_applied,
                         inputs.airspeed_cmd_mps, inputs.altitude_cmd_m)
        th, el, *flags = self.views["out"].tolist()
        return LongitudinalOutputs(th, el, *(int(f) for f in flags))

    def internals(self, prefix: str = "") -> dict[str, float | np.ndarray]:
        """``AdaptiveEnergyController.internals()`` (arrays are views), after ``prefix``."""
        names = self._names.get(prefix)
        if names is None:
            names = self._names[prefix] = (
                tuple(prefix + n for n in DEBUG),
                {prefix + n: self.views[s] for n, s in ARRAYS.items()})
        out: dict[str, float | np.ndarray] = dict(zip(names[0], self.views["debug"].tolist(),
                                                      strict=True))
        out.update(names[1])
        return out
