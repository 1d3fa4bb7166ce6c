"""Chapter 7's CG-MRAC in the lateral loop, compiled: ``ccf_step`` is one frame of
``LateralLoop.step`` with ``companion.lateral.CCFLateralLaw`` around
``cg_mrac_lateral.LateralCGMRAC`` (Eq 7.5-7.30): x = T x_p, the CCF command R r, the
samples and filters (7.16-7.20), the update laws of Eq 7.21 (the linear parts implicit,
projected, bounded), the reference models (7.7, 7.13) and the decoupled second-order
governors of Eq 7.30 (``command_governor.SecondOrderGovernor``, one per chain), in the
reference's order; the decisions taken on the text are in those classes' docstrings.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..command_governor import SecondOrderGovernor
from .layout import Layout, seg
from .linalg import (
    advance_reference,
    bounded_matrix,
    bounded_vector,
    foh_update,
    matvec,
    nominal,
    projected_column,
    rank_one_solve,
    rbf,
    tmatvec,
    zoh_update,
)

N, M_IN, S_D, S_T = 4, 2, 5, 16  # CCF states, inputs, phi_delta and RBF sizes
S_M = S_D + M_IN + S_T
STATE = Layout([
    ("x", 6), ("z", 2), ("x_ccf", N), ("u", M_IN), ("flags", 1), ("x_r_ccf", N),
    ("x_m_ccf", N), ("z_gov", M_IN), ("r_prev", M_IN), ("v_prev", M_IN + N), ("e_ccf", N),
    ("e_m_ccf", N), ("phi_x", S_D + S_T), ("phi_u", S_T), ("u_n", M_IN), ("u_ad", M_IN),
    ("Delta_u_hat", M_IN), ("Y", M_IN), ("e_Y", M_IN), ("Delta_uf", M_IN),
    ("W_m_hat", (S_M, M_IN)), ("W_u_hat", (S_T, M_IN)), ("Lambda_hat", M_IN), ("fx", N),
    ("fx_last", N), ("fphix", S_D + S_T), ("fphix_last", S_D + S_T), ("fphiu", S_T),
    ("fphiu_last", S_T), ("fun", M_IN), ("fuad", M_IN), ("cascade", 2), ("cascade_last", 2),
    ("x_r", N), ("x_m", N), ("e", N), ("Delta_m_hat", M_IN), ("Delta_uf_hat", M_IN),
    ("Y_hat", M_IN), ("Delta_mf_hat", M_IN),
    # scratch
    ("y4", N), ("phi_m", S_M), ("phi_mf", S_M), ("W_new", S_M * M_IN), ("rhs", S_M * M_IN),
    ("rate", S_M * M_IN), ("g_v", S_M), ("c", M_IN), ("tmp", 6), ("v1", 6), ("w2", M_IN),
    ("lam", M_IN), ("lam_new", M_IN), ("cmd", M_IN), ("applied", M_IN), ("rz", M_IN)])
(X, Z, X_CCF, U, FLAGS, X_R, X_M, Z_GOV, R_PREV, V_PREV, E, E_M, PHI_X, PHI_U, U_N, U_AD,
 DU_HAT, Y_, E_Y, D_UF, W_M, W_U, LAM, FX, FX_LAST, FPHIX, FPHIX_LAST, FPHIU, FPHIU_LAST,
 FUN, FUAD, CASC, CASC_LAST, XR_PHYS, XM_PHYS, E_PHYS, DM_HAT, DUF_HAT, Y_HAT, DMF_HAT,
 Y4, PHI_M, PHI_MF, W_NEW, RHS, RATE, G_V, C, TMP, V1, W2, LAMB, LAM_NEW, CMD, APPLIED,
 RZ) = range(56)
PARAMS = Layout([
    ("T", (N, N)), ("T_inv", (N, N)), ("R", (2, 2)), ("to_scaled", (N, N)),
    ("centers", (S_T, N)), ("inv_two_mu2", S_T), ("A", (N, N)), ("B_pinv", (M_IN, N)),
    ("D_pinv", (M_IN, N)), ("PB", (N, M_IN)), ("PD", (N, M_IN)), ("K_x", (M_IN, N)),
    ("K_r", (M_IN, M_IN)), ("Ad", (N, N)), ("Bd", (N, M_IN)), ("Ad_m", (N, N)),
    ("Bd_m", (N, M_IN)), ("G0", (N, 6)), ("G1", (N, 6)), ("governors", (2, 12)),
    ("scalars", 20)])
(T, T_INV, R_MAP, TO_SCALED, CENTERS, INV_TWO_MU2, A, B_PINV, D_PINV, PB, PD, K_X, K_R, AD,
 BD, AD_M, BD_M, G0, G1, GOVS, SC) = range(21)
N_STATE = len(STATE.names)
# scalars: dt, omega_f, a, b0, b1, Gamma_m, Gamma_u, gamma_1, mu_1, gamma_L Gamma_Lambda,
# W_m (v, eps), W_u (v, eps), Lambda (v, eps), max_step, loop_dt
# governors, per chain j (states 2j, 2j+1, z entry j): a1, a2, d1, b_r, Gamma_0, Gamma_1,
# k_lambda, cascade a, b0, b1, Gamma_f, channel


@njit(cache=True)
def _sample(x, vec, off, par, poff):
    """``LateralCGMRAC._sample``: phi_x = [phi_delta; phi_theta], phi_u, Delta_u_hat =
    W_u^T phi_u, the bases on y = to_scaled x (``MappedBasis``)."""
    y4, phi_x, phi_u = seg(vec, off, Y4), seg(vec, off, PHI_X), seg(vec, off, PHI_U)
    matvec(seg(par, poff, TO_SCALED), N, N, x, y4)
    centers, inv2 = seg(par, poff, CENTERS), seg(par, poff, INV_TWO_MU2)
    for i in range(N):
        phi_x[i] = y4[i]
    phi_x[N] = 1.0
    rbf(y4, centers, N, inv2, phi_x[S_D:])
    rbf(y4, centers, N, inv2, phi_u)
    tmatvec(seg(vec, off, W_U), S_T, M_IN, phi_u, seg(vec, off, DU_HAT))


@njit(cache=True)
def _phi_m(phi_x, u_n, out):
    """phi_m = [phi_delta; u_n; phi_theta] (Assumption 7.1)."""
    for i in range(S_D):
        out[i] = phi_x[i]
    for i in range(M_IN):
        out[S_D + i] = u_n[i]
    for i in range(S_T):
        out[S_D + M_IN + i] = phi_x[S_D + i]


@njit(cache=True)
def _filtered_errors(vec, off, par, poff, omega):
    """``_filtered_errors``: Y, Delta_u,f (7.17 with u_n,f), e_Y (7.22)."""
    fx, fx_last, tmp = seg(vec, off, FX), seg(vec, off, FX_LAST), seg(vec, off, TMP)
    A_ = seg(par, poff, A)
    for i in range(N):
        acc = 0.0
        for j in range(N):
            acc += A_[i * N + j] * fx[j]
        tmp[i] = omega * (fx_last[i] - fx[i]) - acc
    Y, fun = seg(vec, off, Y_), seg(vec, off, FUN)
    matvec(seg(par, poff, B_PINV), M_IN, N, tmp, Y)
    for i in range(M_IN):
        Y[i] -= fun[i]
    matvec(seg(par, poff, D_PINV), M_IN, N, tmp, seg(vec, off, D_UF))
    phi_mf, w2 = seg(vec, off, PHI_MF), seg(vec, off, W2)
    _phi_m(seg(vec, off, FPHIX), fun, phi_mf)
    tmatvec(seg(vec, off, W_M), S_M, M_IN, phi_mf, w2)
    lam, fuad, e_Y = seg(vec, off, LAM), seg(vec, off, FUAD), seg(vec, off, E_Y)
    for i in range(M_IN):
        e_Y[i] = Y[i] - lam[i] * (fuad[i] + w2[i])


@njit(cache=True)
def _update_weights(vec, off, par, poff, sc):
    """Eq 7.21 over the last interval (``LateralCGMRAC._update_weights``)."""
    dt, Gamma_m, Gamma_u, gamma_1, mu_1, gLGL = sc[0], sc[5], sc[6], sc[7], sc[8], sc[9]
    max_step = sc[16]
    phi_m, phi_mf = seg(vec, off, PHI_M), seg(vec, off, PHI_MF)
    _phi_m(seg(vec, off, PHI_X), seg(vec, off, U_N), phi_m)
    _phi_m(seg(vec, off, FPHIX), seg(vec, off, FUN), phi_mf)
    u_adf, Y, e_Y = seg(vec, off, FUAD), seg(vec, off, Y_), seg(vec, off, E_Y)
    lam, lam_new, w2 = seg(vec, off, LAMB), seg(vec, off, LAM_NEW), seg(vec, off, W2)
    lam[:] = seg(vec, off, LAM)
    W, W_new, rhs, rate = seg(vec, off, W_M), seg(vec, off, W_NEW), seg(vec, off, RHS), \
        seg(vec, off, RATE)
    g_v, c, pe = seg(vec, off, G_V), seg(vec, off, C), seg(vec, off, TMP)
    e = seg(vec, off, E)
    # W_m: e_Y = Y - lam (u_ad,f + W^T phi_m,f), its linear part implicit
    tmatvec(seg(par, poff, PB), N, M_IN, e, pe)  # e @ P B_0
    for i in range(S_M):
        for j in range(M_IN):
            k = i * M_IN + j
            rhs[k] = W[k] + (dt * Gamma_m) * (
                -(phi_m[i] * pe[j]) + gamma_1 * (phi_mf[i] * (Y[j] - lam[j] * u_adf[j])))
    for i in range(S_M):
        g_v[i] = Gamma_m * phi_mf[i]
    for j in range(M_IN):
        c[j] = (dt * gamma_1) * lam[j]
    rank_one_solve(g_v, phi_mf, c, rhs, S_M, M_IN, W_new)
    # Lambda (diagonal), explicit with the old W_m, projected onto a ball around I
    tmatvec(W, S_M, M_IN, phi_mf, w2)
    for j in range(M_IN):
        rate[j] = (gLGL * e_Y[j]) * (u_adf[j] + w2[j])
        lam_new[j] = lam[j] - 1.0
    projected_column(lam_new, rate, M_IN, 1, 0, dt, sc[14], sc[15], rhs)
    for j in range(M_IN):
        lam_new[j] = 1.0 + rhs[j]
    bounded_vector(lam, lam_new, max_step)
    seg(vec, off, LAM)[:] = lam
    for k in range(S_M * M_IN):
        rate[k] = (W_new[k] - W[k]) / dt
    for j in range(M_IN):
        projected_column(W, rate, S_M, M_IN, j, dt, sc[10], sc[11], rhs)
    bounded_matrix(W, rhs, S_M, M_IN, max_step)
    # W_u: Delta~_u,f = Delta_u,f - W_u^T phi_u,f, its linear part implicit
    W_u, phi_u, phi_uf = seg(vec, off, W_U), seg(vec, off, PHI_U), seg(vec, off, FPHIU)
    d_uf = seg(vec, off, D_UF)
    tmatvec(seg(par, poff, PD), N, M_IN, e, pe)  # e @ P D_0
    for i in range(S_T):
        for j in range(M_IN):
            k = i * M_IN + j
            rhs[k] = W_u[k] + (dt * Gamma_u) * (-(phi_u[i] * pe[j])
                                                + mu_1 * (phi_uf[i] * d_uf[j]))
    for i in range(S_T):
        g_v[i] = Gamma_u * phi_uf[i]
    for j in range(M_IN):
        c[j] = dt * mu_1
    rank_one_solve(g_v[:S_T], phi_uf, c, rhs[:S_T * M_IN], S_T, M_IN, W_new)
    for k in range(S_T * M_IN):
        rate[k] = (W_new[k] - W_u[k]) / dt
    for j in range(M_IN):
        projected_column(W_u, rate, S_T, M_IN, j, dt, sc[12], sc[13], rhs)
    bounded_matrix(W_u, rhs[:S_T * M_IN], S_T, M_IN, max_step)


@njit(cache=True)
def _governors(vec, off, par, poff):
    """z from the decoupled governors of Eq 7.30 (``BlockGovernor.command`` of two
    ``SecondOrderGovernor``, Eq 5.18-5.19) with the current e_m, e and Delta_u_hat."""
    e_m, e, du = seg(vec, off, E_M), seg(vec, off, E), seg(vec, off, DU_HAT)
    casc, casc_last, z = seg(vec, off, CASC), seg(vec, off, CASC_LAST), seg(vec, off, Z_GOV)
    gov = seg(par, poff, GOVS)
    for j in range(2):
        g = gov[12 * j:12 * j + 12]
        a1, a2, d1, b_r, G0_, G1_, kl, Gf = g[0], g[1], g[2], g[3], g[4], g[5], g[6], g[10]
        ch = int(g[11])
        v1 = casc[j]
        r1 = Gf * (casc_last[j] - casc[j])
        em0, em1, e0, e1 = e_m[2 * j], e_m[2 * j + 1], e[2 * j], e[2 * j + 1]
        E1 = em1 - d1 * v1 + G0_ * em0
        q1 = -d1 * (du[ch] - v1) + kl * e0
        z[j] = (em0 * (-a1 + a2 * G0_ - G0_**2) + E1 * (G0_ + G1_ - a2) + kl * e1
                - d1 * (r1 + a2 * v1) + G0_ * q1) / b_r


@njit(cache=True)
def ccf_step(beta, p, r, phi_bank, beta_cmd, phi_cmd, ail, rud, hold, vec, par, idx):
    """One frame (``LateralLoop.step`` with ``CCFLateralLaw``); u in the ``u`` segment.
    Returns 0, or 2 if u is not finite."""
    off, poff = idx[:N_STATE + 1], idx[N_STATE + 1:]
    sc = seg(par, poff, SC)
    omega, a, b0, b1, loop_dt = sc[1], sc[2], sc[3], sc[4], sc[17]
    x6, zl, x, flags = seg(vec, off, X), seg(vec, off, Z), seg(vec, off, X_CCF), \
        seg(vec, off, FLAGS)
    cmd, applied, rz, tmp = seg(vec, off, CMD), seg(vec, off, APPLIED), seg(vec, off, RZ), \
        seg(vec, off, TMP)
    x6[0], x6[1], x6[2], x6[3], x6[4], x6[5] = beta, p, r, phi_bank, zl[0], zl[1]
    cmd[0], cmd[1] = beta_cmd, phi_cmd
    applied[0], applied[1] = ail, rud
    matvec(seg(par, poff, T), N, N, x6, x)  # x = T x_p
    Rm = seg(par, poff, R_MAP)
    r0 = Rm[0] * beta_cmd + Rm[1] * phi_cmd
    r1 = Rm[2] * beta_cmd + Rm[3] * phi_cmd
    x_r, x_m, r_prev, v_prev = seg(vec, off, X_R), seg(vec, off, X_M), seg(vec, off, R_PREV), \
        seg(vec, off, V_PREV)
    e, e_m, du = seg(vec, off, E), seg(vec, off, E_M), seg(vec, off, DU_HAT)
    casc, casc_last = seg(vec, off, CASC), seg(vec, off, CASC_LAST)
    gov = seg(par, poff, GOVS)
    u_n, u_ad, z = seg(vec, off, U_N), seg(vec, off, U_AD), seg(vec, off, Z_GOV)
    if flags[0] == 0.0:
        _sample(x, vec, off, par, poff)
        seg(vec, off, FX)[:] = x
        seg(vec, off, FX_LAST)[:] = x
        seg(vec, off, FPHIX)[:] = seg(vec, off, PHI_X)
        seg(vec, off, FPHIX_LAST)[:] = seg(vec, off, PHI_X)
        seg(vec, off, FPHIU)[:] = seg(vec, off, PHI_U)
        seg(vec, off, FPHIU_LAST)[:] = seg(vec, off, PHI_U)
        seg(vec, off, FUN)[:] = applied
        seg(vec, off, FUAD)[:] = 0.0
        seg(vec, off, LAM)[:] = 1.0
        _filtered_errors(vec, off, par, poff, omega)
        x_r[:] = x
        x_m[:] = x
        for j in range(2):
            ch = int(gov[12 * j + 11])
            casc[j], casc_last[j] = du[ch], du[ch]
        r_prev[0], r_prev[1] = r0, r1
        v_prev[0], v_prev[1] = du[0], du[1]
        v_prev[2:] = x
        e[:] = 0.0
        e_m[:] = 0.0
        flags[0] = 1.0
    else:
        _update_weights(vec, off, par, poff, sc)
        foh_update(seg(vec, off, FX), seg(vec, off, FX_LAST), x, a, b0, b1)
        fuad = seg(vec, off, FUAD)
        zoh_update(fuad, u_ad, a)
        for i in range(M_IN):
            tmp[i] = applied[i] - u_ad[i]
        zoh_update(seg(vec, off, FUN), tmp[:M_IN], a)
        _sample(x, vec, off, par, poff)
        foh_update(seg(vec, off, FPHIX), seg(vec, off, FPHIX_LAST), seg(vec, off, PHI_X), a,
                   b0, b1)
        foh_update(seg(vec, off, FPHIU), seg(vec, off, FPHIU_LAST), seg(vec, off, PHI_U), a,
                   b0, b1)
        _filtered_errors(vec, off, par, poff, omega)
        # the references (``GovernedReferenceLaw._advance_references``)
        v1 = seg(vec, off, V1)
        v1[0], v1[1] = du[0], du[1]
        v1[2:] = x
        for i in range(M_IN):
            rz[i] = r_prev[i] + z[i]
        Ad_m, Bd_m, G0_, G1_ = seg(par, poff, AD_M), seg(par, poff, BD_M), seg(par, poff, G0), \
            seg(par, poff, G1)
        for i in range(N):
            a_ = 0.0
            for j in range(N):
                a_ += Ad_m[i * N + j] * x_m[j]
            b_ = 0.0
            for j in range(M_IN):
                b_ += Bd_m[i * M_IN + j] * rz[j]
            c0 = 0.0
            c1 = 0.0
            for j in range(6):
                c0 += G0_[i * 6 + j] * v_prev[j]
                c1 += G1_[i * 6 + j] * (v1[j] - v_prev[j])
            tmp[i] = ((a_ + b_) + c0) + c1
        x_m[:] = tmp[:N]
        advance_reference(seg(par, poff, AD), seg(par, poff, BD), N, M_IN, x_r, r_prev, tmp)
        for j in range(2):
            g = gov[12 * j:12 * j + 12]
            ch = int(g[11])
            casc[j] = g[7] * casc[j] + g[8] * casc_last[j] + g[9] * du[ch]
            casc_last[j] = du[ch]
        r_prev[0], r_prev[1] = r0, r1
        v_prev[:] = v1
        for i in range(N):
            e[i] = x_m[i] - x[i]
            e_m[i] = x_r[i] - x_m[i]
    # control (``LateralCGMRAC._control``): u_n = -K_x x + K_r (r + z), u_ad = -W_m^T phi_m
    _governors(vec, off, par, poff)
    rz[0], rz[1] = r0 + z[0], r1 + z[1]
    nominal(seg(par, poff, K_X), seg(par, poff, K_R), M_IN, N, M_IN, x, rz, u_n)
    phi_m, w2 = seg(vec, off, PHI_M), seg(vec, off, W2)
    _phi_m(seg(vec, off, PHI_X), u_n, phi_m)
    W = seg(vec, off, W_M)
    tmatvec(W, S_M, M_IN, phi_m, w2)
    u = seg(vec, off, U)
    for i in range(M_IN):
        u_ad[i] = -w2[i]
        u[i] = u_n[i] + u_ad[i]
    _internals(vec, off, par, poff, x)
    if not hold:
        zl[0] = zl[0] + loop_dt * (beta_cmd - beta)
        zl[1] = zl[1] + loop_dt * (phi_cmd - phi_bank)
    for i in range(M_IN):
        if not np.isfinite(u[i]):
            return 2
    return 0


@njit(cache=True)
def _internals(vec, off, par, poff, x):
    """``CCFLateralLaw.internals`` beyond the state: the physical x_r, x_m, e and the
    estimates Delta_m_hat (= W_m^T phi_m), Delta_uf_hat, Y_hat, Delta_mf_hat."""
    T_inv, tmp = seg(par, poff, T_INV), seg(vec, off, TMP)
    x_r = seg(vec, off, X_R)
    matvec(T_inv, N, N, x_r, seg(vec, off, XR_PHYS))
    matvec(T_inv, N, N, seg(vec, off, X_M), seg(vec, off, XM_PHYS))
    for i in range(N):
        tmp[i] = x_r[i] - x[i]
    matvec(T_inv, N, N, tmp[:N], seg(vec, off, E_PHYS))
    W = seg(vec, off, W_M)
    seg(vec, off, DM_HAT)[:] = seg(vec, off, W2)
    tmatvec(seg(vec, off, W_U), S_T, M_IN, seg(vec, off, FPHIU), seg(vec, off, DUF_HAT))
    Y, e_Y, y_hat = seg(vec, off, Y_), seg(vec, off, E_Y), seg(vec, off, Y_HAT)
    for i in range(M_IN):
        y_hat[i] = Y[i] - e_Y[i]
    phi_mf = seg(vec, off, PHI_MF)
    _phi_m(seg(vec, off, FPHIX), seg(vec, off, FUN), phi_mf)
    tmatvec(W, S_M, M_IN, phi_mf, seg(vec, off, DMF_HAT))


INTERNALS = {  # CCFLateralInternals name -> state segment
    "x_r_ccf": "x_r_ccf", "x_m_ccf": "x_m_ccf", "e_ccf": "e_ccf", "e_m_ccf": "e_m_ccf",
    "W_m_hat": "W_m_hat", "W_u_hat": "W_u_hat", "Lambda_hat": "Lambda_hat", "u_n": "u_n",
    "u_ad": "u_ad", "Delta_m_hat": "Delta_m_hat", "Delta_u_hat": "Delta_u_hat",
    "Delta_uf": "Delta_uf", "Delta_uf_hat": "Delta_uf_hat", "Y": "Y", "Y_hat": "Y_hat",
    "e_Y": "e_Y", "Delta_mf_hat": "Delta_mf_hat", "x_r": "x_r", "x_m": "x_m", "e": "e",
    "Delta_hat": "Delta_m_hat", "Delta_f": "Y", "W_hat": "W_m_hat", "z": "z", "x": "x"}


def _governor_row(gov: SecondOrderGovernor, channel: int) -> list[float]:
    stage = gov.cascade.stages[0]
    a1, a2 = gov.coeffs.a
    return [a1, a2, gov.coeffs.d[0], gov.coeffs.b_r, *gov.gammas, gov.k_lambda,
            float(stage._a), float(stage._b0), float(stage._b1), float(stage.omega), channel]


class CompiledCCF:
    """``LateralLoop.step`` with the reference ``CCFLateralLaw`` ``law`` (which gives the
    constants) on ``ccf_step``; the interface of ``lateral.CompiledLateral``."""

    def __init__(self, law, loop_dt: float, integrated: tuple[int, int]) -> None:
        if tuple(integrated) != (0, 3):
            raise ValueError("the compiled CG-MRAC loop integrates beta and phi (x_p[0], [3])")
        self.loop_dt = float(loop_dt)
        self.state = STATE.buffer()
        self.par = PARAMS.buffer()
        self.idx = np.concatenate([STATE.offsets, PARAMS.offsets]).astype(np.int64)
        self.set_law(law)
        self.views = STATE.views(self.state)
        self.views["Lambda_hat"][:] = 1.0  # Lambda_hat(0) = I, as the reference
        self._templates: dict[str, dict[str, np.ndarray]] = {}
        state = self.state.copy()
        for _ in range(2):  # compile (or load from the cache) and warm, on a scratch copy
            ccf_step(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, state, self.par, self.idx)

    def set_law(self, law) -> None:
        """Take the constants of ``law`` (a ``CCFLateralLaw`` of the same design), keeping
        every state."""
        inner, g = law.inner, law.inner.gains
        d = inner.design
        rbf_ = inner.theta_basis.inner
        gov = inner.governor
        if (inner.s_delta, inner.s_theta, inner.unmatched_basis.size) != (S_D, S_T, S_T) \
                or len(gov.governors) != 2 or not all(
                    isinstance(o, SecondOrderGovernor) for o in gov.governors) \
                or [b.states for b in gov.blocks] != [(0, 1), (2, 3)] \
                or [b.command for b in gov.blocks] != [0, 1]:
            raise ValueError("the compiled CG-MRAC is the lateral loop's of chapter 7 (4 CCF "
                             "states, two second-order chains, 5 + 16 regressors)")
        f = inner.f_x
        sc = np.zeros(20)
        sc[:18] = [inner.dt, float(f.omega), float(f._a), float(f._b0), float(f._b1),
                   g.Gamma_m, g.Gamma_u, g.gamma_1, g.mu_1, g.gamma_L * g.Gamma_Lambda,
                   g.W_m_bound.theta_max, g.W_m_bound.epsilon, g.W_u_bound.theta_max,
                   g.W_u_bound.epsilon, g.Lambda_bound.theta_max, g.Lambda_bound.epsilon,
                   inner.max_weight_step or 0.0, self.loop_dt]
        fresh = PARAMS.buffer()
        PARAMS.pack(fresh, {
            "T": law.ccf.T, "T_inv": law.ccf.T_inv, "R": law.R,
            "to_scaled": inner.theta_basis.M, "centers": rbf_.centers,
            "inv_two_mu2": rbf_._inv_two_mu2, "A": d.A, "B_pinv": inner.B_pinv,
            "D_pinv": inner.D_pinv, "PB": inner.PB, "PD": inner.PD, "K_x": d.K_x,
            "K_r": d.K_r, "Ad": inner.reference.Ad, "Bd": inner.reference.Bd,
            "Ad_m": inner.auxiliary.Ad, "Bd_m": inner.auxiliary.Bd, "G0": inner.auxiliary.G0,
            "G1": inner.auxiliary.G1,
            "governors": [_governor_row(o, b.channel)
                          for o, b in zip(gov.governors, gov.blocks, strict=True)],
            "scalars": sc})
        self.par[:] = fresh

    def step(self, beta: float, p: float, r: float, phi: float, beta_cmd: float,
             phi_cmd: float, aileron: float, rudder: float, hold: bool) -> int:
        """One frame; u in ``views["u"]``. The kernel's status (0: fine)."""
        return ccf_step(beta, p, r, phi, beta_cmd, phi_cmd, aileron, rudder, hold, self.state,
                        self.par, self.idx)

    def internals(self, prefix: str = "") -> dict[str, float | np.ndarray]:
        """``CCFLateralLaw.internals`` and the loop's z and x (views), after ``prefix``."""
        template = self._templates.get(prefix)
        if template is None:
            template = self._templates[prefix] = {
                prefix + name: self.views[s] for name, s in INTERNALS.items()}
        return dict(template)
