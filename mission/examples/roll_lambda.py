"""Thesis 4.3.1: first-order roll with 80 % loss of aileron effectiveness (Lambda = 0.2).

Laws compared as in 4.3.1, with Table 4.2's gains: the nominal law (Eq 2.4), standard MRAC
(Eq 2.10), CMRAC (Eq 2.19) and IR-CMRAC (Eq 4.21). Standard MRAC is Eq 2.10 on the aggregated
regressor of Eq 4.4 (``CMRACLambda`` with gamma_c = 0), which is the form in which
``u = -W_hat^T phi`` can match the plant with Lambda unknown.

Not given in the text, chosen here: the command (a staircase of roll-rate steps 1, -0.5,
0.5, -1 rad/s, 5 s each: steps like the thesis's figures, rich enough to excite the five
parameters of Theta), the horizon (100 s), p0 = 0, and the projection bounds of IR-CMRAC
(radius 30 for the columns of W_hat and N_W, 10 for Theta_hat; never reached here).

Also reproduced: two defects of the text, as evidence for the decisions in
``companion.control.ir_cmrac`` -- the N_W law as printed (gradient ascent) and the explicit
step of Eq 4.14 over a long run (600 s).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from companion.control.bases import Basis
from companion.control.cmrac_lambda import CMRACLambdaGains, ideal_weights
from companion.control.design import Design
from companion.control.ir_cmrac import IRCMRAC, IRCMRACGains
from companion.control.law import Law
from companion.control.projection import ProjectionBound, projected_step
from companion.control.registry import build_law
from mission.examples import save_figure
from mission.examples.context import ExampleContext, ExampleResult
from plant_bridge.thesis_plants.roll import (
    LAMBDA_LOSS,
    ROLL_PHI_W_NAMES,
    W_TRUE,
    make_roll_plant,
    roll_matrices,
    roll_phi_w,
)

KEY = "roll_lambda"
DT = 0.01                      # 100 Hz (4.3.1)
T_FINAL = 100.0
T_LONG = 600.0
LAW_NAMES = ("nominal", "std_mrac", "cmrac", "ir_cmrac")
# Table 4.2 (IR-CMRAC column; CMRAC's gamma_lambda is gamma_c of Eq 2.19)
TABLE_4_2_IR = IRCMRACGains(Gamma=1.0, Gamma_Theta=1.0, gamma_y=1.0, gamma_1=1.0, gamma_2=1.0,
                            gamma_3=1.0, gamma_4=1.0, gamma_lambda=10.0, Gamma_Lambda=1.0,
                            Gamma_W=10.0, omega_f=1.0)
TABLE_4_2_CMRAC = CMRACLambdaGains(Gamma=1.0, gamma_c=10.0, Gamma_Lambda=1.0, omega_f=1.0)
W_BOUND = ProjectionBound(30.0, 5.0)
THETA_BOUND = ProjectionBound(10.0, 2.0)


class RollBasis(Basis):
    """phi_w = [1, p|p|] (4.3.1)."""

    size = 2
    names = list(ROLL_PHI_W_NAMES)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return roll_phi_w(x)


def staircase(t: float) -> float:
    """The roll-rate command used here (rad/s): 1, -0.5, 0.5, -1, each held 5 s."""
    return (1.0, -0.5, 0.5, -1.0)[int(t // 5.0) % 4]


def roll_design() -> Design:
    """4.3.1: K_x = 1, K_r = 2 (A_r = -2, B_r = 2), Q = 2."""
    A, B = roll_matrices()
    return Design(A, B, K_x=[[1.0]], K_r=[[2.0]], Q=[[2.0]])


# the laws of 4.3 by their names here: (registry name, Table 4.2's gains, options)
ROLL_LAWS = {
    "nominal": ("nominal", None, {}),
    "std_mrac": ("cmrac_lambda", replace(TABLE_4_2_CMRAC, gamma_c=0.0), {}),
    "cmrac": ("cmrac_lambda", TABLE_4_2_CMRAC, {}),
    "ir_cmrac": ("ir_cmrac", TABLE_4_2_IR,
                 {"W_bound": W_BOUND, "N_W_bound": W_BOUND, "Theta_bound": THETA_BOUND}),
}


def make_law(name: str, design: Design, basis: Basis, **gains: float) -> Law:
    """The laws of 4.3 with Table 4.2's gains (``gains`` change any of them)."""
    if name not in ROLL_LAWS:
        raise ValueError(f"unknown law {name!r}; known: {', '.join(LAW_NAMES)}")
    registered, table, options = ROLL_LAWS[name]
    return build_law(registered, design, basis, DT,
                     replace(table, **gains) if table is not None else None, **options)


class PrintedAscentNW(IRCMRAC):
    """IR-CMRAC with the N_W law exactly as printed in Eq 4.18 / 4.21:
    ``N_W' = -Gamma_W Proj{N_W, (N_1 - N_W Lambda_hat^T) Lambda_hat}`` (gradient *ascent*),
    stepped explicitly. Only to reproduce the defect; never use it to fly."""

    name = "ir_cmrac_printed_nw"

    def _n_w_step(self, N_1: np.ndarray) -> np.ndarray:
        y = (N_1 - self.N_W * self.Lambda_hat) * self.Lambda_hat
        if self.N_W_bound is None:
            return self.N_W - self.dt * self.Gamma_W @ y
        return projected_step(self.N_W, -self.Gamma_W @ y, self.dt, self.N_W_bound)


@dataclass
class Trace:
    """A run sampled at every step (arrays over time, first axis)."""

    law: str
    t: np.ndarray
    x: np.ndarray
    x_r: np.ndarray
    r: np.ndarray
    u: np.ndarray
    internals: dict[str, np.ndarray] = field(default_factory=dict)
    diverged_at: float | None = None
    reason: str = ""


Stepper = Callable[[np.ndarray, np.ndarray], np.ndarray]


def simulate(law: Law, plant_step: Stepper, x0: np.ndarray, applied: Callable[[], np.ndarray],
             command: Callable[[float], float], T: float,
             keep: tuple[str, ...] = ("W_hat", "Lambda_hat", "e_Y", "Theta_hat", "N_W",
                                      "Delta_f", "Delta_f_hat", "Lambda_regressor", "Y")
             ) -> Trace:
    """Closed loop at DT for T seconds. A divergence (plant or law) ends the run early and is
    recorded (``diverged_at``), so that a comparison can report it instead of crashing."""
    n_steps = int(round(T / DT))
    x = np.array(x0, dtype=float)
    ts, xs, xrs, rs, us = [], [], [], [], []
    rec: dict[str, list] = {}
    diverged_at, reason = None, ""
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(n_steps):
            t = k * DT
            r = np.array([command(t)])
            try:
                u = law.step(x, r, applied())
                internals = law.internals()
                x_next = plant_step(u, r)
            except (ValueError, FloatingPointError, np.linalg.LinAlgError) as err:
                diverged_at, reason = t, f"{type(err).__name__}: {err}"
                break
            ts.append(t)
            xs.append(x)
            xrs.append(internals.get("x_r", np.full_like(x, np.nan)))
            rs.append(r)
            us.append(u)
            for name in keep:
                if name in internals:
                    rec.setdefault(name, []).append(np.array(internals[name], dtype=float))
            x = x_next
    return Trace(law.name, np.array(ts), np.array(xs), np.array(xrs), np.array(rs),
                 np.array(us), {k: np.array(v) for k, v in rec.items()}, diverged_at, reason)


def run_roll(law: Law, T: float = T_FINAL, substeps: int = 4,
             command: Callable[[float], float] = staircase) -> Trace:
    """One law on the roll of Eq 4.23 with Lambda = 0.2, from p0 = 0."""
    plant = make_roll_plant(LAMBDA_LOSS, W_TRUE, 0.0, DT, substeps)
    return simulate(law, lambda u, r: plant.step(u), plant.x.copy(),
                    lambda: plant.applied_mean, command, T)


def _fmt_s(t: float | None) -> str:
    return "never" if t is None else f"{t:.2f}"


def rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(v)))) if np.size(v) else float("nan")


def tracking_figures(trace: Trace, state: int = 0) -> dict[str, float]:
    """Tracking RMS of x[state] - x_r[state] over the whole run and its last 20 %."""
    err = trace.x_r[:, state] - trace.x[:, state]
    tail = err[int(0.8 * len(err)):]
    return {"tracking_rms": rms(err), "tracking_rms_last20pct": rms(tail)}


def estimate_figures(trace: Trace, W_true: np.ndarray, Lambda_true: float) -> dict:
    """Final Lambda_hat and weight errors, and how Lambda_hat moved."""
    out: dict = {}
    if "W_hat" in trace.internals:
        W = trace.internals["W_hat"]
        err = np.linalg.norm((W - W_true).reshape(len(W), -1), axis=1)
        out["weight_error_final"] = float(err[-1])
        out["weight_error_relative_final"] = float(err[-1] / np.linalg.norm(W_true))
        out["W_hat_final"] = W[-1].ravel().tolist()
    if "Lambda_hat" in trace.internals:
        lam = trace.internals["Lambda_hat"][:, 0]
        out["lambda_hat_final"] = float(lam[-1])
        out["lambda_hat_max"] = float(lam.max())
        out["lambda_hat_min"] = float(lam.min())
        within = np.abs(lam - Lambda_true) <= 0.05 * Lambda_true
        # first time after which Lambda_hat stays within 5 % of the truth
        stays = np.flatnonzero(~within)
        out["lambda_within_5pct_from_s"] = (
            float(trace.t[0]) if stays.size == 0 else
            float(trace.t[stays[-1] + 1]) if stays[-1] + 1 < len(lam) else None)
        half = len(lam) // 2
        out["lambda_hat_change_second_half"] = float(lam[-1] - lam[half])
    if "e_Y" in trace.internals and "Y" in trace.internals:
        t10 = trace.t >= 10.0
        out["e_Y_rms_after_10s"] = rms(trace.internals["e_Y"][t10])
        out["Y_rms_after_10s"] = rms(trace.internals["Y"][t10])
    if "Theta_hat" in trace.internals:
        out["Theta_hat_final"] = trace.internals["Theta_hat"][-1].ravel().tolist()
    return out


def control_activity(trace: Trace) -> float:
    """Mean |du/dt| (1/s): the high-frequency content of the control input."""
    return float(np.mean(np.abs(np.diff(trace.u[:, 0]))) / DT) if len(trace.u) > 1 else 0.0


def ascent_nw_run(T: float = 10.0) -> dict:
    """The printed N_W law (no projection): |N_W| over the first seconds, divergence time."""
    design, basis = roll_design(), RollBasis()
    law = PrintedAscentNW(design, basis, TABLE_4_2_IR, DT)
    trace = run_roll(law, T, substeps=1)
    nw = np.linalg.norm(trace.internals["N_W"].reshape(len(trace.t), -1), axis=1)
    at = {f"N_W_norm_at_{s}s": float(nw[min(int(s / DT), len(nw) - 1)]) for s in (0.5, 1.0)}
    grow = np.flatnonzero(nw > 10 * nw[0])
    return {**at, "N_W_norm_initial": float(nw[0]),
            "N_W_exceeds_10x_initial_at_s": float(trace.t[grow[0]]) if grow.size else None,
            "diverged_at_s": trace.diverged_at, "reason": trace.reason}


def long_run(theta_step: str, T: float = T_LONG) -> tuple[Trace, dict]:
    """IR-CMRAC (no projection, so nothing hides a divergence) over T with the given Theta
    step; returns the trace and its figures."""
    design, basis = roll_design(), RollBasis()
    law = IRCMRAC(design, basis, TABLE_4_2_IR, DT, theta_step=theta_step)
    trace = run_roll(law, T, substeps=1)
    theta = trace.internals["Theta_hat"].reshape(len(trace.t), -1)
    fig = {"diverged_at_s": trace.diverged_at, "reason": trace.reason,
           "theta_max_abs": float(np.abs(theta).max()),
           "lambda_hat_final": float(trace.internals["Lambda_hat"][-1, 0])}
    return trace, fig


def plot_comparison(traces: dict[str, Trace], W_true: np.ndarray, out_dir: Path, prefix: str,
          state_label: str, weight_names: list[str], Lambda_true: float) -> list[Path]:
    import matplotlib.pyplot as plt

    paths = []
    names = list(traces)
    # tracking
    fig, axes = plt.subplots(len(names), 1, figsize=(8, 2.2 * len(names)), sharex=True)
    for ax, name in zip(np.atleast_1d(axes), names, strict=True):
        tr = traces[name]
        ax.plot(tr.t, tr.r[:, 0], "k:", lw=0.8, label="r")
        ax.plot(tr.t, tr.x_r[:, 0], "k--", lw=1.0, label="x_r")
        ax.plot(tr.t, tr.x[:, 0], lw=1.2, label=state_label)
        ax.set_ylabel(name)
        ax.legend(loc="upper right", fontsize=7)
    np.atleast_1d(axes)[-1].set_xlabel("t (s)")
    fig.suptitle(f"{prefix}: tracking")
    paths.append(save_figure(fig, out_dir / f"{prefix}_tracking.png"))
    # estimates: Lambda_hat and weights vs truth (dashed)
    adaptive = [n for n in names if "W_hat" in traces[n].internals]
    fig, axes = plt.subplots(len(adaptive) + 1, 1, figsize=(8, 2.4 * (len(adaptive) + 1)),
                             sharex=True)
    ax = axes[0]
    for n in adaptive:
        if n != "std_mrac":
            ax.plot(traces[n].t, traces[n].internals["Lambda_hat"][:, 0], label=n)
    ax.axhline(Lambda_true, color="k", ls="--", lw=1, label="Lambda")
    ax.set_ylabel("Lambda_hat")
    ax.legend(fontsize=7)
    for ax, n in zip(axes[1:], adaptive, strict=True):
        W = traces[n].internals["W_hat"][:, :, 0]
        for i in range(W.shape[1]):
            line, = ax.plot(traces[n].t, W[:, i], lw=1.0, label=weight_names[i])
            ax.axhline(W_true[i, 0], color=line.get_color(), ls="--", lw=0.8)
        ax.set_ylabel(f"W_hat {n}")
        ax.legend(fontsize=6, ncol=3)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"{prefix}: estimates (dashed: true)")
    paths.append(save_figure(fig, out_dir / f"{prefix}_estimates.png"))
    # control input, uncertainty estimate, e_Y and weight-error norms
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for n in names:
        axes[0].plot(traces[n].t, traces[n].u[:, 0], lw=0.9, label=n)
    axes[0].set_ylabel("u")
    axes[0].legend(fontsize=7)
    for n in adaptive:
        tr = traces[n]
        phi = np.array([np.concatenate([x, r, roll_phi_w(x)]) for x, r in zip(tr.x, tr.r,
                                                                               strict=True)])
        line, = axes[1].plot(tr.t, np.sum(tr.internals["W_hat"][:, :, 0] * phi, axis=1),
                             lw=0.9, label=f"W_hat^T phi {n}")
        axes[1].plot(tr.t, phi @ W_true[:, 0], ls="--", lw=0.8, color=line.get_color())
        axes[3].semilogy(tr.t, np.linalg.norm(tr.internals["W_hat"][:, :, 0] - W_true[:, 0],
                                              axis=1) + 1e-12, label=n)
    axes[1].set_ylabel("Delta (dashed: true)")
    axes[1].legend(fontsize=6)
    for n in adaptive:
        if n != "std_mrac":
            axes[2].plot(traces[n].t, traces[n].internals["e_Y"][:, 0], lw=0.8, label=n)
    axes[2].set_ylabel("e_Y")
    axes[2].legend(fontsize=7)
    axes[3].set_ylabel("||W_hat - W||")
    axes[3].legend(fontsize=7)
    axes[3].set_xlabel("t (s)")
    fig.suptitle(f"{prefix}: control, uncertainty estimate, e_Y, weight error")
    paths.append(save_figure(fig, out_dir / f"{prefix}_signals.png"))
    return paths


def _plot_long(implicit: Trace, explicit: Trace, out_dir: Path) -> Path:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 3.2))
    for tr, label in ((implicit, "implicit (SPD solve)"), (explicit, "explicit Euler")):
        th = np.abs(tr.internals["Theta_hat"].reshape(len(tr.t), -1)).max(axis=1)
        ax.semilogy(tr.t, th, label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("max |Theta_hat|")
    ax.set_title("Eq 4.14 at 100 Hz, roll with Lambda = 0.2")
    ax.legend()
    path = out_dir / "roll_lambda_theta_step_long_run.png"
    return save_figure(fig, path)


def run(ctx: ExampleContext) -> ExampleResult:
    design, basis = roll_design(), RollBasis()
    W_true = ideal_weights(design, LAMBDA_LOSS, W_TRUE)
    traces: dict[str, Trace] = {}
    figures: dict = {"W_true": W_true.ravel().tolist(), "lambda_true": LAMBDA_LOSS}
    for name in LAW_NAMES:
        traces[name] = run_roll(make_law(name, design, basis))
        fig = {**tracking_figures(traces[name]),
               **estimate_figures(traces[name], W_true, LAMBDA_LOSS)}
        figures[name] = fig
        ctx.progress(f"{name}: tracking RMS {fig['tracking_rms']:.4f}"
                     + (f", Lambda_hat {fig['lambda_hat_final']:.4f}"
                        if "lambda_hat_final" in fig and name != "std_mrac" else "")
                     + (f", |W~| {fig['weight_error_final']:.4f}"
                        if "weight_error_final" in fig else ""))
    figures["lambda_hat"] = {n: figures[n]["lambda_hat_final"] for n in ("cmrac", "ir_cmrac")}
    figures["weight_error"] = {n: figures[n]["weight_error_final"]
                               for n in ("std_mrac", "cmrac", "ir_cmrac")}
    figures["tracking_rms"] = {n: figures[n]["tracking_rms"] for n in LAW_NAMES}
    asc = figures["printed_ascent_nw"] = ascent_nw_run()
    ctx.progress(f"printed (ascent) N_W law: |N_W| {asc['N_W_norm_initial']:.2f} -> "
                 f"{asc['N_W_norm_at_1.0s']:.2f} at 1 s, "
                 f"run ended at {_fmt_s(asc['diverged_at_s'])} s")
    long_implicit, fig_i = long_run("implicit")
    ctx.progress(f"Eq 4.14 implicit step, {T_LONG:.0f} s: "
                 f"max|Theta_hat| {fig_i['theta_max_abs']:.3f}")
    long_explicit, fig_e = long_run("explicit")
    ctx.progress(f"Eq 4.14 explicit step: diverged at {_fmt_s(fig_e['diverged_at_s'])} s")
    figures["theta_step_long_run"] = {"implicit": fig_i, "explicit": fig_e}
    plots = plot_comparison(traces, W_true, ctx.out_dir, "roll_lambda", "p",
                  AggregatedNames.roll, LAMBDA_LOSS)
    plots.append(_plot_long(long_implicit, long_explicit, ctx.out_dir))
    how = {
        "lambda_hat": "final Lambda_hat after 100 s at 100 Hz, Table 4.2 gains, staircase "
                      "roll-rate command (1, -0.5, 0.5, -1 rad/s, 5 s each), p0 = 0",
        "weight_error": "Frobenius norm of W_hat - W at 100 s, W the aggregated ideal of "
                        "Eq 4.4 [Lambda^-1 K_x, -Lambda^-1 K_r, w]",
        "tracking_rms": "RMS of x_r - p over the 100 s run",
        "printed_ascent_nw": "IR-CMRAC with Eq 4.18's N_W law as printed (leading minus), no "
                             "projection, explicit step",
        "theta_step_long_run": "IR-CMRAC (no projection) for 600 s with Eq 4.14 stepped "
                               "implicitly (SPD solve) vs explicitly (Euler)",
    }
    f = figures
    report = "\n".join([
        "## Roll with 80 % aileron loss (thesis 4.3.1)",
        "",
        "| law | tracking RMS | last 20 % | Lambda_hat (true 0.2) | weight error |",
        "| --- | --- | --- | --- | --- |",
        *[f"| {n} | {f[n]['tracking_rms']:.4f} | {f[n]['tracking_rms_last20pct']:.4f} | "
          f"{f[n]['lambda_hat_final']:.4f} | {f[n]['weight_error_final']:.4f} |"
          if n in ("cmrac", "ir_cmrac") else
          f"| {n} | {f[n]['tracking_rms']:.4f} | {f[n]['tracking_rms_last20pct']:.4f} | - | "
          + (f"{f[n]['weight_error_final']:.4f}" if "weight_error_final" in f[n] else "-")
          + " |" for n in LAW_NAMES],
        "",
        f"CMRAC's Lambda_hat moves the wrong way (1 -> {f['cmrac']['lambda_hat_max']:.3f}) "
        f"while e_Y stays small (RMS {f['cmrac']['e_Y_rms_after_10s']:.4f} after 10 s): its "
        "regressor u_f + W_hat^T phi_f vanishes as W_hat settles (u = -W_hat^T phi), so it "
        "freezes wherever it is. IR-CMRAC's Lambda_hat stays within 5 % of 0.2 from "
        f"{f['ir_cmrac']['lambda_within_5pct_from_s']} s.",
        "",
        f"Printed N_W law (gradient ascent): |N_W| {f['printed_ascent_nw']['N_W_norm_initial']:.2f}"
        f" -> {f['printed_ascent_nw']['N_W_norm_at_1.0s']:.2f} at 1 s; run ended at "
        f"{_fmt_s(f['printed_ascent_nw']['diverged_at_s'])} s.",
        f"Eq 4.14 over {T_LONG:.0f} s: implicit max|Theta_hat| "
        f"{fig_i['theta_max_abs']:.3f}; explicit diverged at {_fmt_s(fig_e['diverged_at_s'])} s.",
    ])
    return ExampleResult(figures=figures, how=how, report_md=report, plots=plots)


class AggregatedNames:
    """Names of the aggregated regressor's entries, for the plots."""

    roll = ["p", "r", *ROLL_PHI_W_NAMES]
    roll_integrator = ["p", "x_i", "r", *ROLL_PHI_W_NAMES]
