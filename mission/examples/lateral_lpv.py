"""7.4: lateral control without gain scheduling. One nominal design and one reference model at
CAS 30 m/s flown across the Appendix A models while the airspeed oscillates (undamped phugoid),
with the matched nonlinearity of Eq 7.26: nominal law, standard MRAC (Eq 2.10), CMRAC
(Eq 2.16) and chapter 7's CG-MRAC (Eq 7.13, 7.21, governors of Eq 7.30) compared as in 7.4.2.

Every law runs on the CCF states x = T x_p of 7.3.1 with the design of 7.4.1 (A_p0, B_p0 of
7.4.1; omega_1 = omega_2 = 1.6 rad/s, zeta_1 = zeta_2 = 0.86, K_r = 2.56 I; the K_x this gives
matches 7.4.1's printed K_x, whose two rows the extraction ran together). Gains of 7.4.1:
k_lambda = Gamma_f = Gamma_m = gamma_1 = mu_1 = 10, omega_f = Gamma_0 = 5, Gamma_1 = 15,
Gamma_u = Gamma_Lambda = 1, 100 Hz, every estimate and filter from zero (Lambda_hat from I,
see companion/control/cg_mrac_lateral.py).

Choices where the text is silent (also in results.json under ``how``):

- Command: bank +-25 deg square wave of 20 s period (+25 from 1 s to 11 s, then -25, ...),
  zero sideslip, 90 s (three phugoid periods). The CCF command is r = [T_1; T_3] x_p,cmd with
  x_p,cmd = [0, 0, phi_cmd, 0] (x_1 is mostly -0.096 beta, x_3 mostly 0.040 phi).
  +-30 deg (3.5's maneuver) was tried: with the 5 m/s phugoid the nominal law diverges after
  11 s (it is bounded for +-30 deg with a phugoid of 4 m/s, and for +-25 deg with 5 m/s).
- Airspeed: 30 + 5 sin(2 pi t / 30) m/s (plant_bridge/thesis_plants/lateral_lpv.py).
- Q = I (Eq 2.3) for every law. MRAC and CMRAC use the same learning rate Gamma = Gamma_m = 10
  and CMRAC gamma_c = gamma_1 = 10, omega_f = 5; their regressor is phi_delta and phi_theta
  (all CG-MRAC's regressors that are functions of the state; they cannot see u_n).
- Bases (not given in 7.4): phi_delta = the 7 distinct terms of Eq 7.26 (|phi| r once);
  phi_theta = phi_u = 81 Gaussian kernels on a 3^4 grid over the physical states scaled by
  (0.1 rad, 0.3 rad/s, 0.5 rad, 0.5 rad/s) for (beta, r, phi, p), centers at -1, 0, 1 and
  unit width in the scaled space (``MappedBasis`` evaluates them on T^-1 x).
- Projection bounds: ||W_m column|| <= 10, ||W_u column|| <= 1, ||Lambda_hat - 1|| <= 0.8
  (tolerances 1, 0.1, 0.1). No surface limits (the text gives none); max |u| is reported.
- Metrics: bank error phi - phi_r with phi_r = (T^-1 x_r)_3, x_r the ideal reference model
  of Eq 7.7 from x_r(0) = 0 (the same for every law); sideslip peak max |beta| (the command is
  zero sideslip). True unmatched uncertainty: everything the plant does outside span(B_0),
  Delta_u = D_0^+ (T f(t, x_p, u) - A_0 x), which is exactly what Eq 7.17 filters.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from companion.control.bases import ConcatBasis, FunctionBasis, RBFBasis, grid_centers
from companion.control.cg_mrac_lateral import (
    GainsCh7,
    LateralCCFDesign,
    LateralCGMRAC,
    MappedBasis,
    lateral_ccf_design,
)
from companion.control.cmrac import CMRACGains
from companion.control.law import Law, ReferenceModel
from companion.control.mrac import MRACGains
from companion.control.projection import ProjectionBound
from companion.control.registry import build_law
from companion.control.validation import NonFiniteError
from mission.examples import save_figure
from mission.examples.context import ExampleContext, ExampleResult
from plant_bridge.thesis_plants.lateral_lpv import (
    NOMINAL_A_P0,
    NOMINAL_B_P0,
    LateralLPVPlant,
    lateral_lpv_plant,
)

KEY = "lateral_lpv"
LAWS = ("nominal", "mrac", "cmrac", "cg_mrac")
LABELS = {"nominal": "nominal", "mrac": "standard MRAC", "cmrac": "CMRAC",
          "cg_mrac": "CG-MRAC (ch 7)"}
DIVERGENCE_RAD = 3.0  # |beta|, |phi| (rad) or |r|, |p| (rad/s) beyond this: diverged


def _delta_terms() -> FunctionBasis:
    """The distinct regressors of Eq 7.26 on x_p = [beta, r, phi, p]."""
    return FunctionBasis(
        [lambda xp: abs(xp[0]) * xp[1], lambda xp: abs(xp[1]) * xp[1],
         lambda xp: abs(xp[2]) * xp[1], lambda xp: np.sin(xp[0]),
         lambda xp: abs(xp[2]) * xp[3], lambda xp: abs(xp[3]) * xp[3],
         lambda xp: np.sin(xp[2])],
        names=["|beta|r", "|r|r", "|phi|r", "sin beta", "|phi|p", "|p|p", "sin phi"])


@dataclass(frozen=True)
class LateralExample:
    """Plant, design, bases, gains and command of 7.4 (module docstring)."""

    plant: LateralLPVPlant
    ccf: LateralCCFDesign
    delta_basis: MappedBasis
    rbf: MappedBasis
    gains: GainsCh7
    Gamma_mrac: float = 10.0
    gamma_c: float = 10.0
    bank_deg: float = 25.0
    bank_period_s: float = 20.0
    bank_start_s: float = 1.0
    t_final: float = 90.0
    dt: float = 0.01
    notes: dict[str, str] = field(default_factory=dict)

    def make_law(self, name: str) -> Law:
        """``cg_mrac`` (Eq 7.21, with its three bases and governors), else the registry's law
        on [phi_delta, RBF] (MRAC and CMRAC at ``Gamma_mrac``, CMRAC's omega_f chapter 7's)."""
        design = self.ccf.design
        if name == "cg_mrac":
            return LateralCGMRAC(design, self.ccf.D_0, self.delta_basis, self.rbf, self.rbf,
                                 self.gains, self.dt)
        gains = {"mrac": MRACGains(self.Gamma_mrac),
                 "cmrac": CMRACGains(self.Gamma_mrac, self.gamma_c, self.gains.omega_f)}
        return build_law(name, design, ConcatBasis(self.delta_basis, self.rbf), self.dt,
                         gains.get(name))

    def bank_command(self, t: float) -> float:
        """phi_cmd (rad): +-bank_deg square wave from bank_start_s."""
        if t < self.bank_start_s:
            return 0.0
        phase = (t - self.bank_start_s) % self.bank_period_s
        return float(np.deg2rad(self.bank_deg) * (1.0 if phase < self.bank_period_s / 2
                                                  else -1.0))

    def command(self, t: float) -> np.ndarray:
        """CCF command r = [T_1; T_3] [0, 0, phi_cmd, 0]."""
        return self.ccf.T[[0, 2], 2] * self.bank_command(t)


def default_example(amplitude_mps: float = 5.0, **overrides) -> LateralExample:
    """7.4 with 7.4.1's numbers and the choices of the module docstring."""
    ccf = lateral_ccf_design(NOMINAL_A_P0, NOMINAL_B_P0, (1.6, 1.6), (0.86, 0.86), np.eye(4))
    scale = np.diag([1 / 0.1, 1 / 0.3, 1 / 0.5, 1 / 0.5])
    rbf = MappedBasis(RBFBasis(grid_centers([-1.0] * 4, [1.0] * 4, 3), 1.0),
                      scale @ ccf.T_inv)
    gains = GainsCh7(Gamma_m=10.0, Gamma_u=1.0, Gamma_Lambda=1.0, gamma_1=10.0, mu_1=10.0,
                     omega_f=5.0, k_lambda=10.0, W_m_bound=ProjectionBound(10.0, 1.0),
                     W_u_bound=ProjectionBound(1.0, 0.1),
                     Lambda_bound=ProjectionBound(0.8, 0.1))
    return LateralExample(plant=lateral_lpv_plant(amplitude_mps=amplitude_mps), ccf=ccf,
                          delta_basis=MappedBasis(_delta_terms(), ccf.T_inv), rbf=rbf,
                          gains=gains, **overrides)


@dataclass
class LateralRun:
    """One closed-loop run sampled at dt (rows: samples)."""

    law: str
    t: np.ndarray
    xp: np.ndarray
    x: np.ndarray
    u: np.ndarray
    phi_cmd: np.ndarray
    xp_ref: np.ndarray
    x_ref: np.ndarray
    airspeed: np.ndarray
    unmatched_true: np.ndarray
    matched_true: np.ndarray
    diverged_at: float | None
    internals: dict[str, np.ndarray]

    @property
    def bank_error_deg(self) -> np.ndarray:
        return np.rad2deg(self.xp[:, 2] - self.xp_ref[:, 2])

    @property
    def bank_rms_deg(self) -> float:
        if self.diverged_at is not None:
            return float("inf")
        return float(np.sqrt(np.mean(self.bank_error_deg**2)))

    @property
    def sideslip_peak_deg(self) -> float:
        if self.diverged_at is not None:
            return float("inf")
        return float(np.rad2deg(np.abs(self.xp[:, 0]).max()))


RECORDS = {
    "nominal": (),
    "mrac": ("Delta_hat",),
    "cmrac": ("Delta_hat",),
    "cg_mrac": ("x_m", "e", "e_m", "z", "Delta_u_hat", "Delta_m_hat", "e_Y", "Lambda_hat",
                "W_m_hat", "W_u_hat", "Delta_uf", "Delta_uf_hat"),
}


def simulate(example: LateralExample, law_name: str, t_final: float | None = None,
             record: tuple[str, ...] | None = None) -> LateralRun:
    """Fly one law on the LPV plant from rest with the bank command (module docstring)."""
    t_final = example.t_final if t_final is None else float(t_final)
    if not np.isfinite(t_final) or t_final <= 0:
        raise ValueError(f"t_final must be positive, got {t_final}")
    law = example.make_law(law_name)
    record = RECORDS[law_name] if record is None else record
    dt = example.dt
    ccf = example.ccf
    T, T_inv, A_0, B_0, D_0 = ccf.T, ccf.T_inv, ccf.A_0, ccf.B_0, ccf.D_0
    sim = example.plant.plant(dt=dt)
    ref = ReferenceModel(ccf.design.A_r, ccf.design.B_r, dt)
    ref.reset(np.zeros(4))
    steps = int(round(t_final / dt))
    cols: dict[str, list] = {k: [] for k in ("t", "xp", "x", "u", "phi_cmd", "x_ref", "V",
                                             "du", "dm")}
    rec: dict[str, list] = {name: [] for name in record}
    u_applied = np.zeros(2)
    diverged_at = None
    for k in range(steps + 1):
        t = k * dt
        r = example.command(t)
        x = T @ sim.x
        try:
            u = law.step(x, r, u_applied)
        except NonFiniteError:
            diverged_at = t
            break
        xdot = T @ example.plant.dynamics(t, sim.x, u)
        cols["t"].append(t)
        cols["xp"].append(sim.x.copy())
        cols["x"].append(x)
        cols["u"].append(u.copy())
        cols["phi_cmd"].append(example.bank_command(t))
        cols["x_ref"].append(ref.x_r.copy())
        cols["V"].append(example.plant.airspeed(t))
        cols["du"].append(D_0.T @ (xdot - A_0 @ x))
        cols["dm"].append(B_0.T @ (xdot - A_0 @ x) - u)
        if record:
            info = law.internals()
            for name in record:
                rec[name].append(np.array(info[name], dtype=float))
        if k == steps:
            break
        ref.advance(r)
        try:
            xp = sim.step(u)
        except FloatingPointError:
            diverged_at = t + dt
            break
        u_applied = sim.applied_mean
        if np.abs(xp).max() > DIVERGENCE_RAD:
            diverged_at = t + dt
            break
    x_ref = np.array(cols["x_ref"])
    return LateralRun(law=law_name, t=np.array(cols["t"]), xp=np.array(cols["xp"]),
                      x=np.array(cols["x"]), u=np.array(cols["u"]),
                      phi_cmd=np.array(cols["phi_cmd"]), xp_ref=x_ref @ T_inv.T, x_ref=x_ref,
                      airspeed=np.array(cols["V"]), unmatched_true=np.array(cols["du"]),
                      matched_true=np.array(cols["dm"]), diverged_at=diverged_at,
                      internals={k: np.array(v) for k, v in rec.items()})


def unmatched_figures(run: LateralRun, settle_s: float = 5.0) -> dict:
    """CG-MRAC's unmatched estimate W_u_hat^T phi_u(x) against the true Delta_u, per channel
    (1: enters x_3, the bank chain; 2: enters x_1, the sideslip chain), after ``settle_s``."""
    late = run.t >= settle_s
    est = run.internals["Delta_u_hat"][late]
    true = run.unmatched_true[late]
    err = est - true
    out = {}
    for i, name in enumerate(("bank_chain", "sideslip_chain")):
        rms_true = float(np.sqrt(np.mean(true[:, i] ** 2)))
        rms_err = float(np.sqrt(np.mean(err[:, i] ** 2)))
        corr = float(np.corrcoef(est[:, i], true[:, i])[0, 1]) if rms_true > 0 else 0.0
        out[name] = {"rms_true": rms_true, "rms_error": rms_err,
                     "relative_rms_error": rms_err / rms_true if rms_true > 0 else float("inf"),
                     "correlation": corr}
    out["settle_s"] = settle_s
    return out


def figures_of(runs: dict[str, LateralRun]) -> dict:
    figs: dict = {
        "bank_rms_deg": {n: r.bank_rms_deg for n, r in runs.items()},
        "sideslip_peak_deg": {n: r.sideslip_peak_deg for n, r in runs.items()},
        "bank_max_error_deg": {n: (float(np.abs(r.bank_error_deg).max())
                                   if r.diverged_at is None else float("inf"))
                               for n, r in runs.items()},
        "sideslip_rms_deg": {n: (float(np.rad2deg(np.sqrt(np.mean(r.xp[:, 0] ** 2))))
                                 if r.diverged_at is None else float("inf"))
                             for n, r in runs.items()},
        "max_abs_u_deg": {n: float(np.rad2deg(np.abs(r.u).max())) for n, r in runs.items()},
        "diverged_at_s": {n: r.diverged_at for n, r in runs.items()},
    }
    if "cg_mrac" in runs and runs["cg_mrac"].diverged_at is None:
        cg = runs["cg_mrac"]
        figs["cg_mrac_unmatched"] = unmatched_figures(cg)
        figs["cg_mrac_max_abs_e_m"] = [float(v) for v in np.abs(cg.internals["e_m"]).max(0)]
        figs["cg_mrac_final_Lambda_hat"] = [float(v) for v in cg.internals["Lambda_hat"][-1]]
    for name in ("mrac", "cmrac"):
        r = runs.get(name)
        if r is not None and r.diverged_at is None:
            late = r.t >= 5.0
            err = r.internals["Delta_hat"][late] - r.matched_true[late]
            figs[f"{name}_matched_rms_error"] = [float(v) for v in np.sqrt(np.mean(err**2, 0))]
    return figs


def _plots(example: LateralExample, runs: dict[str, LateralRun], out_dir: Path) -> list[Path]:
    import matplotlib.pyplot as plt

    paths: list[Path] = []

    def save(fig, name: str) -> None:
        paths.append(save_figure(fig, out_dir / f"{KEY}_{name}.png"))

    any_run = next(iter(runs.values()))
    fig, ax = plt.subplots(figsize=(8, 3))
    ax.plot(any_run.t, any_run.airspeed)
    ax.set_ylabel("CAS [m/s]")
    ax.set_xlabel("t [s]")
    ax.set_title("Fig 7.2: airspeed during the undamped phugoid")
    ax.grid(True)
    save(fig, "airspeed")

    # Figs 7.3, 7.4, 7.6, 7.8: command tracking per law
    fig, axes = plt.subplots(len(runs), 2, figsize=(11, 2.6 * len(runs)), sharex=True,
                             squeeze=False)
    for row, (name, run) in zip(axes, runs.items(), strict=True):
        row[0].plot(run.t, np.rad2deg(run.phi_cmd), "k:", label="phi_cmd")
        row[0].plot(run.t, np.rad2deg(run.xp_ref[:, 2]), "k--", label="phi_r")
        row[0].plot(run.t, np.rad2deg(run.xp[:, 2]), label="phi")
        row[0].set_ylabel("bank [deg]")
        row[1].plot(run.t, np.rad2deg(run.xp_ref[:, 0]), "k--", label="beta_r")
        row[1].plot(run.t, np.rad2deg(run.xp[:, 0]), label="beta")
        row[1].set_ylabel("sideslip [deg]")
        end = "" if run.diverged_at is None else f", diverged at {run.diverged_at:.1f} s"
        row[0].set_title(f"{LABELS[name]}: bank RMS error {run.bank_rms_deg:.2f} deg{end}")
        row[1].set_title(f"{LABELS[name]}: peak sideslip {run.sideslip_peak_deg:.2f} deg")
        for ax in row:
            ax.grid(True)
            ax.legend(loc="upper right", fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    save(fig, "tracking")

    cg = runs.get("cg_mrac")
    if cg is not None and cg.diverged_at is None:
        # Fig 7.9: transformed states x, x_m, x_r
        fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
        for i, ax in enumerate(axes):
            ax.plot(cg.t, cg.x[:, i], label=f"x{i + 1}")
            ax.plot(cg.t, cg.internals["x_m"][:, i], "--", label=f"x_m{i + 1}")
            ax.plot(cg.t, cg.x_ref[:, i], "k:", label=f"x_r{i + 1}")
            ax.grid(True)
            ax.legend(loc="upper right", fontsize=7)
        axes[0].set_title("Fig 7.9: CG-MRAC transformed states")
        axes[-1].set_xlabel("t [s]")
        save(fig, "cg_states")
        # Fig 7.11: unmatched uncertainty estimate vs true
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for i, (ax, lab) in enumerate(zip(axes, ("Delta_u1 (bank chain, x3)",
                                                 "Delta_u2 (sideslip chain, x1)"), strict=True)):
            ax.plot(cg.t, cg.unmatched_true[:, i], "k", lw=1.5, label="true (plant)")
            ax.plot(cg.t, cg.internals["Delta_u_hat"][:, i], "--", label="W_u_hat^T phi_u")
            ax.set_title(f"Fig 7.11: {lab}")
            ax.grid(True)
            ax.legend(loc="upper right", fontsize=7)
        axes[-1].set_xlabel("t [s]")
        save(fig, "unmatched")
        # Fig 7.10: e_Y and the matched estimate
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        axes[0].plot(cg.t, cg.internals["e_Y"])
        axes[0].set_title("Fig 7.10: e_Y = Y - Y_hat (Eq 7.22)")
        axes[1].plot(cg.t, cg.internals["Lambda_hat"])
        axes[1].set_title("Lambda_hat (Eq 7.21)")
        axes[1].set_xlabel("t [s]")
        for ax in axes:
            ax.grid(True)
        save(fig, "cg_matched")
    # Figs 7.5, 7.7: matched estimates of MRAC and CMRAC vs the true matched term
    names = [n for n in ("mrac", "cmrac") if n in runs and runs[n].diverged_at is None]
    if names:
        fig, axes = plt.subplots(2, len(names), figsize=(6 * len(names), 6), sharex=True,
                                 squeeze=False)
        for j, name in enumerate(names):
            run = runs[name]
            for i, ch in enumerate(("rudder", "aileron")):
                ax = axes[i, j]
                ax.plot(run.t, run.matched_true[:, i], "k", label="true")
                ax.plot(run.t, run.internals["Delta_hat"][:, i], "--", label="estimate")
                ax.set_title(f"{LABELS[name]}: matched, {ch} channel")
                ax.grid(True)
                ax.legend(loc="upper right", fontsize=7)
        for ax in axes[-1]:
            ax.set_xlabel("t [s]")
        save(fig, "matched")
    return paths


def run(ctx: ExampleContext) -> ExampleResult:
    example = default_example()
    runs: dict[str, LateralRun] = {}
    for name in LAWS:
        runs[name] = simulate(example, name)
        r = runs[name]
        state = (f"diverged at {r.diverged_at:.2f} s" if r.diverged_at is not None else
                 f"bank RMS {r.bank_rms_deg:.3f} deg, peak sideslip "
                 f"{r.sideslip_peak_deg:.3f} deg")
        ctx.progress(f"{name}: {state}")
    figures = figures_of(runs)
    figures["t_final_s"] = example.t_final
    how = {
        "bank_rms_deg": ("RMS over the whole run of phi - phi_r, phi_r = (T^-1 x_r)_3 with x_r "
                         "the ideal reference model (Eq 7.7) from rest; Infinity: diverged"),
        "sideslip_peak_deg": "max |beta| over the run (zero sideslip commanded)",
        "cg_mrac_unmatched": ("W_u_hat^T phi_u(x) against the true D_0^+ (T f(t,x_p,u) - A_0 x) "
                              "per channel, after 5 s: RMS of the true term, RMS error, "
                              "correlation"),
        "command": (f"bank +-{example.bank_deg:g} deg square wave, period "
                    f"{example.bank_period_s:g} s from {example.bank_start_s:g} s, zero "
                    f"sideslip, {example.t_final:g} s at {1 / example.dt:g} Hz"),
        "airspeed": (f"30 + {example.plant.amplitude_mps:g} sin(2 pi t / "
                     f"{example.plant.period_s:g}) m/s over Appendix A (CAS 24..36, two "
                     "entries corrected, see plant_bridge/thesis_plants/lateral_lpv.py)"),
        "choices": "see mission/examples/lateral_lpv.py docstring (bases, Q = I, bounds)",
    }
    plots = _plots(example, runs, ctx.out_dir)
    un = figures.get("cg_mrac_unmatched", {})
    lines = [
        "## Lateral CG-MRAC without gain scheduling (7.4)",
        "",
        f"Command: {how['command']}. Airspeed: {how['airspeed']}.",
        "",
        "| law | bank RMS error [deg] | max bank error [deg] | peak sideslip [deg] |",
        "| --- | --- | --- | --- |",
        *[f"| {LABELS[n]} | {figures['bank_rms_deg'][n]:.3f} | "
          f"{figures['bank_max_error_deg'][n]:.3f} | {figures['sideslip_peak_deg'][n]:.3f} |"
          for n in LAWS],
        "",
    ]
    if un:
        lines += [
            "CG-MRAC unmatched estimate against the true unmatched term (after 5 s): "
            + "; ".join(f"{ch}: RMS {un[ch]['rms_true']:.2e}, error RMS "
                        f"{un[ch]['rms_error']:.2e}, correlation {un[ch]['correlation']:.3f}"
                        for ch in ("bank_chain", "sideslip_chain")) + ".",
            "",
        ]
    lines += [f"![{p.stem}]({p.name})" for p in plots]
    return ExampleResult(figures=figures, how=how, report_md="\n".join(lines), plots=plots)
