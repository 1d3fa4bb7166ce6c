"""The lateral loop with a law of the registry, compiled: ``lateral_step`` is one frame of
``companion.lateral.LateralLoop.step`` (x = [x_p, z], the law, the integrators) with the law
``nominal`` (``NominalLaw``, Eq 2.4), ``mrac`` (``StandardMRAC``, Eq 2.10), ``cmrac``
(``CMRAC``, Eq 2.16, implicit) or ``ir_mrac`` (``IRMRAC``, Eq 3.4, implicit, Phi and M of
Eq 3.2 by the trapezoidal rule), on the basis of 3.5.2 (states, bias, RBF).

``CompiledLateral`` takes the constants from the reference law object (``build_law``): the
same matrices, gains and basis, so that a retune is a new reference object's constants
written over the old ones (``set_law``), every state kept.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..bases import BiasBasis, ConcatBasis, RBFBasis, StateBasis
from ..cmrac import CMRAC, FilteredMRAC
from ..ir_mrac import IRMRAC
from ..law import Law
from ..mrac import StandardMRAC
from ..nominal import NominalLaw
from .layout import Layout, seg
from .linalg import (
    advance_reference,
    bounded_matrix,
    cholesky_solve,
    foh_update,
    matvec,
    nominal,
    rank_one_solve,
    rbf,
    tmatvec,
    zoh_update,
)

NOMINAL, MRAC, CMRAC_KIND, IR_MRAC = 0, 1, 2, 3
KINDS = {NominalLaw: NOMINAL, StandardMRAC: MRAC, CMRAC: CMRAC_KIND, IRMRAC: IR_MRAC}

# state and scratch segments (order = the kernel's indices below)
(X, Z, X_R, R_PREV, PHI, E, DELTA_F, XF, XF_LAST, UF, RF, RF_LAST, PHIF, PHIF_LAST, U,
 DELTA_HAT, DELTA_F_HAT, DELTA_F_TILDE, PHI_TRACE, M_TILDE_NORM, FLAGS, W_HAT, PHI_INT,
 M_INT, PHIF_RATE, TMP_N, V_M, PHIF_PREV, DF_PREV, G_V, C_M, W_NEW, LHS, Y4, CMD,
 APPLIED) = range(36)
N_STATE = 36
# constant segments
(K_X, K_R, AD, BD, A, B_PINV, E_R, PB, GAMMA, GAMMA_INV, CENTERS, INV_TWO_MU2, INV_SCALE,
 SCALARS) = range(14)
N_PARAMS = 14
# SCALARS: dt, omega_f, a, b0, b1, gamma_c, gamma_1, gamma_2, gamma_m, max_step, has_E_r,
# loop_dt. idx = [state offsets, constant offsets, n, m, q, s, kind, select[4], integrated[2]]


def state_layout(n: int, m: int, q: int, s: int) -> Layout:
    return Layout([("x", n), ("z", q), ("x_r", n), ("r_prev", q), ("phi", s), ("e", n),
                   ("Delta_f", m), ("xf", n), ("xf_last", n), ("uf", m), ("rf", q),
                   ("rf_last", q), ("phi_f", s), ("phif_last", s), ("u", m),
                   ("Delta_hat", m), ("Delta_f_hat", m), ("Delta_f_tilde", m),
                   ("Phi_trace", 1), ("M_tilde_norm", 1), ("flags", 1), ("W_hat", (s, m)),
                   ("Phi", (s, s)), ("M", (s, m)), ("phif_rate", s),
                   # scratch
                   ("tmp_n", n), ("v_m", m), ("phif_prev", s), ("df_prev", m), ("g_v", s),
                   ("c_m", m), ("W_new", (s, m)), ("lhs", (s, s)), ("y4", 4), ("cmd", q),
                   ("applied", m)])


def param_layout(n: int, m: int, q: int, s: int, k: int) -> Layout:
    return Layout([("K_x", (m, n)), ("K_r", (m, q)), ("Ad", (n, n)), ("Bd", (n, q)),
                   ("A", (n, n)), ("B_pinv", (m, n)), ("E_r", (n, q)), ("PB", (n, m)),
                   ("Gamma", (s, s)), ("Gamma_inv", (s, s)), ("centers", (k, 4)),
                   ("inv_two_mu2", k), ("inv_scale", 4), ("scalars", 12)])


@njit(cache=True)
def _basis(x, n, sel, inv_scale, centers, inv_two_mu2, phi, y4):
    """phi = [x, 1, RBF(x[select] * inv_scale)] (``states_rbf_bias``, 3.5.2)."""
    for i in range(n):
        phi[i] = x[i]
    phi[n] = 1.0
    for i in range(4):
        y4[i] = x[sel[i]] * inv_scale[i]
    rbf(y4, centers, 4, inv_two_mu2, phi[n + 1:])


@njit(cache=True)
def _read_filters(xf, xf_last, rf, uf, A_, E_r, B_pinv, n, m, q, omega, has_E_r, tmp,
                  delta_f):
    """Delta_f = B^+ (x_f' - A x_f - E_r r_f) - u_f (``filtered_uncertainty``, Eq 2.13)."""
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += A_[i * n + j] * xf[j]
        res = omega * (xf_last[i] - xf[i]) - acc
        if has_E_r:
            acc = 0.0
            for j in range(q):
                acc += E_r[i * q + j] * rf[j]
            res = res - acc
        tmp[i] = res
    matvec(B_pinv, m, n, tmp, delta_f)
    for i in range(m):
        delta_f[i] -= uf[i]


@njit(cache=True)
def _phi_f_rate(vec, off, omega):
    """phi_f' at the sample (``IRMRAC._read_filters``: the filter's rate as it ran)."""
    phif, last, rate = seg(vec, off, PHIF), seg(vec, off, PHIF_LAST), seg(vec, off, PHIF_RATE)
    for i in range(phif.size):
        rate[i] = omega * (last[i] - phif[i])


@njit(cache=True)
def _update_weights(kind, vec, off, par, poff, n, m, s, sc):
    """The weights' step with the previous sample's data: Eq 2.10 (explicit), Eq 2.16 (the
    gamma_c term implicit, Sherman-Morrison) or Eq 3.4 (``information_step``); then the
    per-column bound. False if the information step has no finite solution."""
    dt, gamma_c, gamma_1, gamma_2, gamma_m, max_step = (
        sc[0], sc[5], sc[6], sc[7], sc[8], sc[9])
    W, phi, phif = seg(vec, off, W_HAT), seg(vec, off, PHI), seg(vec, off, PHIF)
    e, delta_f = seg(vec, off, E), seg(vec, off, DELTA_F)
    Gamma = seg(par, poff, GAMMA)
    v = seg(vec, off, V_M)
    tmatvec(seg(par, poff, PB), n, m, e, v)  # e @ PB
    W_new = seg(vec, off, W_NEW)
    if kind == MRAC:
        for i in range(s):
            for j in range(m):
                acc = 0.0
                for k in range(s):
                    acc += (dt * Gamma[i * s + k]) * (phi[k] * v[j])
                W_new[i * m + j] = W[i * m + j] - acc
    elif kind == CMRAC_KIND:
        rhs = seg(vec, off, LHS)[:s * m]
        for i in range(s):
            for j in range(m):
                acc = 0.0
                for k in range(s):
                    acc += (dt * Gamma[i * s + k]) * (-phi[k] * v[j]
                                                      + gamma_c * (phif[k] * delta_f[j]))
                rhs[i * m + j] = W[i * m + j] + acc
        g_v, c = seg(vec, off, G_V), seg(vec, off, C_M)
        matvec(Gamma, s, s, phif, g_v)
        for j in range(m):
            c[j] = dt * gamma_c
        rank_one_solve(g_v, phif, c, rhs, s, m, W_new)
    else:
        Gamma_inv, Phi, M = seg(par, poff, GAMMA_INV), seg(vec, off, PHI_INT), \
            seg(vec, off, M_INT)
        phif_rate, lhs = seg(vec, off, PHIF_RATE), seg(vec, off, LHS)
        dft = seg(vec, off, C_M)
        tmatvec(W, s, m, phif, dft)
        for j in range(m):
            dft[j] = delta_f[j] - dft[j]
        c1, c2 = dt * gamma_1, dt * gamma_2
        for i in range(s):
            for k in range(i + 1):  # the lower triangle: all cholesky_solve reads
                ff = phif[i] * phif[k]
                lhs[i * s + k] = (Gamma_inv[i * s + k] + gamma_m * ff + c1 * ff) \
                    + c2 * Phi[i * s + k]
        for i in range(s):
            rate = phif_rate[i]
            for j in range(m):
                acc = 0.0
                for k in range(s):
                    acc += (Gamma_inv[i * s + k] + gamma_m * (phif[i] * phif[k])) * W[k * m + j]
                b = (((gamma_m * rate) * dft[j] + (-phi[i]) * v[j])
                     + (gamma_1 * phif[i]) * delta_f[j]) + gamma_2 * M[i * m + j]
                W_new[i * m + j] = acc + dt * b
        if not cholesky_solve(lhs, s, W_new, m):
            return False
        for i in range(s * m):
            if not np.isfinite(W_new[i]):
                return False
    bounded_matrix(W, W_new, s, m, max_step)
    return True


@njit(cache=True)
def lateral_step(beta, p, r, phi_bank, beta_cmd, phi_cmd, ail, rud, hold, vec, par, idx):
    """One frame (``LateralLoop.step``); u (aileron, rudder from trim) in the ``u`` segment.
    Returns 0, 1 if the information step has no finite solution, 2 if u is not finite."""
    off, poff = idx[:N_STATE + 1], idx[N_STATE + 1:N_STATE + N_PARAMS + 2]
    dims = idx[N_STATE + N_PARAMS + 2:]
    n, m, q, s, kind = dims[0], dims[1], dims[2], dims[3], dims[4]
    sel, integrated = dims[5:9], dims[9:11]
    sc = seg(par, poff, SCALARS)
    dt, omega, a, b0, b1, has_E_r, loop_dt = sc[0], sc[1], sc[2], sc[3], sc[4], sc[10], sc[11]
    x, z, x_r, r_prev = seg(vec, off, X), seg(vec, off, Z), seg(vec, off, X_R), \
        seg(vec, off, R_PREV)
    phi, e, flags, tmp = seg(vec, off, PHI), seg(vec, off, E), seg(vec, off, FLAGS), \
        seg(vec, off, TMP_N)
    xf, xf_last, rf, uf = seg(vec, off, XF), seg(vec, off, XF_LAST), seg(vec, off, RF), \
        seg(vec, off, UF)
    phif, delta_f = seg(vec, off, PHIF), seg(vec, off, DELTA_F)
    inv_scale, centers, inv_two_mu2 = seg(par, poff, INV_SCALE), seg(par, poff, CENTERS), \
        seg(par, poff, INV_TWO_MU2)
    A_, E_r, B_pinv = seg(par, poff, A), seg(par, poff, E_R), seg(par, poff, B_PINV)
    y4 = seg(vec, off, Y4)
    x[0], x[1], x[2], x[3] = beta, p, r, phi_bank
    for i in range(q):
        x[n - q + i] = z[i]
    cmd, applied = seg(vec, off, CMD), seg(vec, off, APPLIED)
    cmd[0], cmd[1] = beta_cmd, phi_cmd
    applied[0], applied[1] = ail, rud
    filtered = kind == CMRAC_KIND or kind == IR_MRAC
    if flags[0] == 0.0:
        x_r[:] = x
        r_prev[:] = cmd
        e[:] = 0.0
        if kind != NOMINAL:
            _basis(x, n, sel, inv_scale, centers, inv_two_mu2, phi, y4)
        if filtered:
            xf[:] = x
            xf_last[:] = x
            uf[:] = applied
            rf[:] = cmd
            seg(vec, off, RF_LAST)[:] = cmd
            phif[:] = phi
            seg(vec, off, PHIF_LAST)[:] = phi
            _read_filters(xf, xf_last, rf, uf, A_, E_r, B_pinv, n, m, q, omega, has_E_r,
                          tmp, delta_f)
        if kind == IR_MRAC:
            seg(vec, off, PHI_INT)[:] = 0.0
            seg(vec, off, M_INT)[:] = 0.0
            _phi_f_rate(vec, off, omega)
        flags[0] = 1.0
    else:
        phif_prev, df_prev = seg(vec, off, PHIF_PREV), seg(vec, off, DF_PREV)
        phif_prev[:] = phif
        df_prev[:] = delta_f
        if kind != NOMINAL and not _update_weights(kind, vec, off, par, poff, n, m, s, sc):
            return 1
        advance_reference(seg(par, poff, AD), seg(par, poff, BD), n, q, x_r, r_prev, tmp)
        r_prev[:] = cmd
        if kind != NOMINAL:
            _basis(x, n, sel, inv_scale, centers, inv_two_mu2, phi, y4)
        if filtered:
            foh_update(xf, xf_last, x, a, b0, b1)
            zoh_update(uf, applied, a)
            foh_update(rf, seg(vec, off, RF_LAST), cmd, a, b0, b1)
            foh_update(phif, seg(vec, off, PHIF_LAST), phi, a, b0, b1)
        for i in range(n):
            e[i] = x_r[i] - x[i]
        if filtered:
            _read_filters(xf, xf_last, rf, uf, A_, E_r, B_pinv, n, m, q, omega, has_E_r,
                          tmp, delta_f)
        if kind == IR_MRAC:
            _phi_f_rate(vec, off, omega)
            half = 0.5 * dt
            Phi, M = seg(vec, off, PHI_INT), seg(vec, off, M_INT)
            for i in range(s):
                for j in range(s):
                    Phi[i * s + j] += half * (phif_prev[i] * phif_prev[j] + phif[i] * phif[j])
                for j in range(m):
                    M[i * m + j] += half * (phif_prev[i] * df_prev[j] + phif[i] * delta_f[j])
    u = seg(vec, off, U)
    nominal(seg(par, poff, K_X), seg(par, poff, K_R), m, n, q, x, cmd, u)
    if kind != NOMINAL:
        W = seg(vec, off, W_HAT)
        delta_hat = seg(vec, off, DELTA_HAT)
        tmatvec(W, s, m, phi, delta_hat)
        for i in range(m):
            u[i] = u[i] - delta_hat[i]
        if filtered:
            _filtered_internals(vec, off, m, s, kind == IR_MRAC)
    if not hold:
        for i in range(q):
            z[i] = z[i] + loop_dt * (cmd[i] - x[integrated[i]])
    for i in range(m):
        if not np.isfinite(u[i]):
            return 2
    return 0


@njit(cache=True)
def _filtered_internals(vec, off, m, s, information):
    """Delta_f_hat = W^T phi_f, Delta_f_tilde, and IR-MRAC's trace(Phi), ||M - Phi W||."""
    W, phif = seg(vec, off, W_HAT), seg(vec, off, PHIF)
    dfh, dft, delta_f = seg(vec, off, DELTA_F_HAT), seg(vec, off, DELTA_F_TILDE), \
        seg(vec, off, DELTA_F)
    tmatvec(W, s, m, phif, dfh)
    for i in range(m):
        dft[i] = delta_f[i] - dfh[i]
    if information:
        Phi, M = seg(vec, off, PHI_INT), seg(vec, off, M_INT)
        trace = 0.0
        norm2 = 0.0
        for i in range(s):
            trace += Phi[i * s + i]
            for j in range(m):
                acc = 0.0
                for k in range(s):
                    acc += Phi[i * s + k] * W[k * m + j]
                d = M[i * m + j] - acc
                norm2 += d * d
        seg(vec, off, PHI_TRACE)[0] = trace
        seg(vec, off, M_TILDE_NORM)[0] = np.sqrt(norm2)


INTERNALS = {NOMINAL: ("x_r", "e"), MRAC: ("W_hat", "e", "x_r", "Delta_hat"),
             CMRAC_KIND: ("W_hat", "e", "x_r", "Delta_f", "Delta_f_hat", "Delta_f_tilde",
                          "Delta_hat", "phi_f")}
INTERNALS[IR_MRAC] = INTERNALS[CMRAC_KIND] + ("Phi_trace", "M_tilde_norm")


def _rbf_of(law: Law) -> RBFBasis:
    """The RBF part of a law's 3.5.2 basis ([x, 1, RBF]); ValueError for any other basis."""
    b = getattr(law, "basis", None)
    parts = getattr(b, "bases", ())
    if (len(parts) != 3 or not isinstance(parts[0], StateBasis)
            or list(parts[0].indices) != list(range(law.n)) or not isinstance(parts[1], BiasBasis)
            or not isinstance(parts[2], RBFBasis) or parts[2].select is None
            or parts[2].inv_scale is None or parts[2].centers.shape[1] != 4
            or not isinstance(b, ConcatBasis)):
        raise ValueError("the compiled lateral laws need the basis of 3.5.2 "
                         "(states_rbf_bias with select and scale)")
    return parts[2]


class CompiledLateral:
    """``LateralLoop.step`` of the reference law ``law`` on ``lateral_step``: its design,
    gains and basis copied into the constants, its state in ``state``. ``integrated``: the
    entries of x_p whose command errors the loop integrates (z' = r - x_p[i], dt ``loop_dt``)."""

    def __init__(self, law: Law, loop_dt: float, integrated: tuple[int, int]) -> None:
        kind = KINDS.get(type(law))
        if kind is None:
            raise ValueError(f"no compiled kernel for the law {law.name!r}")
        n, m, q = law.n, law.m, law.q
        if (n, m, q) != (6, 2, 2):
            raise ValueError(f"the compiled lateral loop is 6 states, 2 inputs, 2 commands; "
                             f"got {n}, {m}, {q}")
        self.kind = kind
        s, k = (4, 1) if kind == NOMINAL else (law.basis.size, _rbf_of(law).centers.shape[0])
        self._layout = state_layout(n, m, q, s)
        self._params = param_layout(n, m, q, s, k)
        self.state = self._layout.buffer()
        self.par = self._params.buffer()
        sel = _rbf_of(law).select if kind != NOMINAL else np.arange(4)
        self.idx = np.concatenate([self._layout.offsets, self._params.offsets,
                                   [n, m, q, s, kind, *sel, *integrated]]).astype(np.int64)
        self.loop_dt = float(loop_dt)
        self.set_law(law)
        self.views = self._layout.views(self.state)
        self._names = INTERNALS[kind]
        self._templates: dict[str, dict[str, np.ndarray]] = {}
        self._warm()

    def set_law(self, law: Law) -> None:
        """Take the constants of ``law`` (same kind and sizes), keeping every state."""
        if KINDS.get(type(law)) != self.kind:
            raise ValueError(f"{law.name} is not the compiled loop's law")
        d = law.design
        values: dict[str, object] = {"K_x": d.K_x, "K_r": d.K_r, "Ad": law.reference.Ad,
                                     "Bd": law.reference.Bd, "A": d.A, "E_r": d.E_r}
        sc = np.zeros(12)
        sc[0], sc[10], sc[11] = law.dt, float(d.E_r.any()), self.loop_dt
        if self.kind != NOMINAL:
            rbf_ = _rbf_of(law)
            values.update(PB=law.PB, Gamma=law.Gamma, centers=rbf_.centers,
                          inv_two_mu2=rbf_._inv_two_mu2, inv_scale=rbf_.inv_scale)
            sc[9] = law.max_weight_step or 0.0
        if isinstance(law, FilteredMRAC):
            if law.projection is not None or law.discretization != "implicit":
                raise ValueError("the compiled laws are the implicit ones without projection")
            f = law.filters.x
            values["B_pinv"] = law.B_pinv
            sc[1], sc[2], sc[3], sc[4] = float(f.omega), float(f._a), float(f._b0), float(f._b1)
        if self.kind == CMRAC_KIND:
            sc[5] = law.gamma_c
        if self.kind == IR_MRAC:
            values["Gamma_inv"] = law.Gamma_inv
            sc[6], sc[7], sc[8] = law.gamma_1, law.gamma_2, law.gamma_m
        values["scalars"] = sc
        fresh = self._params.buffer()
        self._params.pack(fresh, values)
        self.par[:] = fresh

    def _warm(self) -> None:
        """Compile (or load from the cache) and run both branches on scratch copies."""
        state = self.state.copy()
        for _ in range(2):
            lateral_step(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, state, self.par,
                         self.idx)

    def step(self, beta: float, p: float, r: float, phi: float, beta_cmd: float,
             phi_cmd: float, aileron: float, rudder: float, hold: bool) -> int:
        """One frame; u in ``views["u"]``. The kernel's status (0: fine)."""
        return lateral_step(beta, p, r, phi, beta_cmd, phi_cmd, aileron, rudder, hold,
                            self.state, self.par, self.idx)

    def internals(self, prefix: str = "") -> dict[str, float | np.ndarray]:
        """The reference law's internals and the loop's z and x (views), each name after
        ``prefix``."""
        template = self._templates.get(prefix)
        if template is None:
            names = (*self._names, "z", "x")
            template = self._templates[prefix] = {prefix + n: self.views[n] for n in names}
        out = dict(template)
        if self.kind == IR_MRAC:
            out[prefix + "Phi_trace"] = float(self.views["Phi_trace"][0])
            out[prefix + "M_tilde_norm"] = float(self.views["M_tilde_norm"][0])
        return out
