"""5.6.1: CG-MRAC on the second-order system with matched and unmatched uncertainty.

The nominal law (Eq 5.5) and standard MRAC (Eq 2.10) are run on the same plant and command
for comparison; the thesis reports both unstable (Fig 5.2, 5.3) and CG-MRAC bounded with x1
following x_r1 (Fig 5.5-5.9).

This module also holds what the 5.6.2 example (``cg_third_order``) shares: the example
configuration, the closed-loop simulation, the figures and the plots.

Choices where the text is silent (also written into results.json under ``how``):

- Command: a square wave of amplitude 1 (+1 for the first half period, then -1), period
  20 s, through the first-order filter of gain 1 rad/s the text names; 60 s.
- omega_f (filters of Eq 2.12) is not given for 5.6.1: the text's one "low-pass filter gain"
  Gamma_f = 10 is used for it too. mu_m is not given: mu_m = gamma_m = 1 (5.6.2 also has
  mu_m = gamma_m). Q = I for P (Eq 2.3). Projection bound of W_u_hat: ||W_u_hat|| <= 20,
  epsilon 1 (Remark 5.1 leaves it open; the runs stay well inside, |W_u_hat| < 5).
- RBF centers of psi: 23 kernels (s_u = 24 with the bias) "uniformly distributed over
  [-4, 4]^2" cannot be a grid (23 is not a square) and Fig 5.4 shows them in 1D: the centers are
  taken on the diagonal, c_i = t_i [1, 1] with t_i evenly spaced over [-4, 4]. (A 5x5 grid was
  also tried in development: similar boundedness, smaller unmatched estimation error.)
- Divergence: a run is stopped and reported as diverged (max |x| = Infinity) when any state
  exceeds 100 in magnitude (25 times the RBF box), or the plant or a law reports a non-finite
  number.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from companion.control.bases import Basis, BiasBasis, ConcatBasis, FunctionBasis, RBFBasis
from companion.control.cg_mrac import CGMRAC, CGMRACGains
from companion.control.command_governor import governor_for
from companion.control.design import Design
from companion.control.filters import FirstOrderLowPass
from companion.control.law import Law
from companion.control.mrac import MRACGains
from companion.control.projection import ProjectionBound
from companion.control.registry import build_law
from companion.control.validation import NonFiniteError
from mission.examples import save_figure
from mission.examples.context import ExampleContext, ExampleResult
from plant_bridge.thesis_plants.unmatched import UnmatchedSystem, second_order_system

KEY = "cg_second_order"

DIVERGENCE_BOUND = 100.0
LAWS = ("nominal", "mrac", "cg_mrac")


@dataclass(frozen=True)
class CGExample:
    """One example of 5.6: the plant, what the controllers know, gains and command."""

    key: str
    title: str
    system: UnmatchedSystem
    design: Design
    phi: Basis
    psi: Basis
    gains: CGMRACGains
    governor_gammas: tuple[float, ...]
    Gamma_f: float
    Gamma_mrac: float = 1.0
    amplitude: float = 1.0
    period_s: float = 20.0
    command_filter: float = 1.0
    t_final: float = 60.0
    dt: float = 0.01
    notes: dict[str, str] = field(default_factory=dict)

    def make_law(self, name: str) -> Law:
        """``cg_mrac`` (Eq 5.13, with its unmatched basis and governor), else the registry's
        law on phi (standard MRAC at ``Gamma_mrac``)."""
        if name == "cg_mrac":
            governor = governor_for(self.design.A_r, self.design.B_r, self.system.D,
                                    self.governor_gammas, self.Gamma_f,
                                    self.gains.k_lambda, self.dt)
            return CGMRAC(self.design, self.phi, self.psi, governor, self.gains, self.dt,
                          D=self.system.D)
        gains = {"mrac": MRACGains(self.Gamma_mrac)}.get(name)
        return build_law(name, self.design, self.phi, self.dt, gains)


def diagonal_rbf_bias(lower: float, upper: float, kernels: int, n: int,
                      width: float) -> ConcatBasis:
    """psi = [1, exp(-||x - t_i 1||^2 / (2 width^2))]: bias + kernels on the box diagonal."""
    t = np.linspace(lower, upper, kernels)
    return ConcatBasis(BiasBasis(), RBFBasis(np.outer(t, np.ones(n)), width))


def second_order_example() -> CGExample:
    """5.6.1 with the thesis's numbers (omega_n = 2, xi = 1.4, Gamma = Gamma_u = 1,
    gamma_m = gamma_1 = gamma_2 = mu_1 = 1, Gamma_f = 10, Gamma_0 = Gamma_1 = 10, k_lambda = 15,
    100 Hz) and the choices listed in the module docstring."""
    system = second_order_system()
    wn, xi = 2.0, 1.4
    A_r = np.array([[0.0, 1.0], [-wn**2, -2.0 * xi * wn]])
    B_r = np.array([[0.0], [wn**2]])
    design = Design.from_reference(system.A, system.B, A_r, B_r, np.eye(2))
    phi = FunctionBasis([lambda x: 1.0, lambda x: abs(x[0]) * x[1],
                         lambda x: abs(x[1]) * x[1], lambda x: x[0] ** 3],
                        names=list(system.phi_names))
    gains = CGMRACGains(Gamma=1.0, Gamma_u=1.0, gamma_m=1.0, gamma_1=1.0, gamma_2=1.0,
                        mu_m=1.0, mu_1=1.0, omega_f=10.0, k_lambda=15.0,
                        W_u_bound=ProjectionBound(20.0, 1.0))
    return CGExample(
        key=KEY, title="5.6.1 second-order system", system=system, design=design, phi=phi,
        psi=diagonal_rbf_bias(-4.0, 4.0, 23, 2, 0.5), gains=gains, governor_gammas=(10.0, 10.0),
        Gamma_f=10.0,
        notes={"omega_f": "not given for 5.6.1: set to the text's Gamma_f = 10",
               "mu_m": "not given for 5.6.1: mu_m = gamma_m = 1"})


@dataclass
class Run:
    """One closed-loop run, sampled at dt (rows: samples)."""

    law: str
    t: np.ndarray
    x: np.ndarray
    r: np.ndarray
    u: np.ndarray
    x_r: np.ndarray
    diverged_at: float | None
    internals: dict[str, np.ndarray]

    @property
    def max_abs_x(self) -> float:
        return float("inf") if self.diverged_at is not None else float(np.abs(self.x).max())


def square_command(example: CGExample) -> Callable[[int], float]:
    """The square wave through the first-order filter of gain ``command_filter`` (exact ZOH)."""
    lp = FirstOrderLowPass(example.command_filter, example.dt, "zoh")
    lp.reset(np.zeros(1))
    values = [0.0]

    def r_at(k: int) -> float:
        while len(values) <= k:
            t = (len(values) - 1) * example.dt
            square = example.amplitude if (t % example.period_s) < example.period_s / 2 \
                else -example.amplitude
            values.append(float(lp.update(np.array([square]))[0]))
        return values[k]

    return r_at


def simulate(example: CGExample, law_name: str, t_final: float | None = None,
             record: tuple[str, ...] = ()) -> Run:
    """Run one law on the example's plant from x0 = 0 with the square command.

    ``record`` names law internals to keep per sample (e.g. "x_m", "W_hat").
    Divergence: |x_i| > DIVERGENCE_BOUND, or a non-finite number in the plant or the law.
    """
    t_final = example.t_final if t_final is None else t_final
    steps = int(round(t_final / example.dt))
    law = example.make_law(law_name)
    plant = example.system.plant(dt=example.dt)
    r_at = square_command(example)
    n = example.system.n
    xs, rs, us, xrs = [], [], [], []
    rec: dict[str, list] = {name: [] for name in record}
    x = plant.x.copy()
    u_applied = np.zeros(example.system.m)
    diverged_at = None
    for k in range(steps + 1):
        r = np.array([r_at(k)])
        try:
            u = law.step(x, r, u_applied)
        except NonFiniteError:
            diverged_at = k * example.dt
            break
        info = law.internals()
        xs.append(x.copy())
        rs.append(r[0])
        us.append(u.copy())
        xrs.append(np.asarray(info["x_r"]).copy())
        for name in record:
            rec[name].append(np.array(info[name], dtype=float).copy())
        if k == steps:
            break
        try:
            x = plant.step(u)
        except FloatingPointError:
            diverged_at = (k + 1) * example.dt
            break
        u_applied = plant.applied_mean
        if not np.all(np.isfinite(x)) or np.abs(x).max() > DIVERGENCE_BOUND:
            diverged_at = (k + 1) * example.dt
            break
    t = np.arange(len(xs)) * example.dt
    return Run(law=law_name, t=t, x=np.array(xs).reshape(-1, n), r=np.array(rs),
               u=np.array(us).reshape(len(xs), -1), x_r=np.array(xrs).reshape(-1, n),
               diverged_at=diverged_at,
               internals={name: np.array(v) for name, v in rec.items()})


CG_RECORD = ("x_m", "e", "e_m", "W_hat", "W_u_hat", "Delta_hat", "Delta_u_hat", "z")


def cg_figures(example: CGExample, run: Run, settle_s: float = 5.0) -> dict:
    """Tracking and estimation figures of a CG-MRAC run (``settle_s``: start of the window
    that excludes the initial transient of the weights)."""
    e_x1 = run.x[:, 0] - run.x_r[:, 0]
    true_du = np.array([example.system.unmatched(x)[0] for x in run.x])
    true_d = np.array([example.system.matched(x)[0] for x in run.x])
    est_du = run.internals["Delta_u_hat"][:, 0]
    est_d = run.internals["Delta_hat"][:, 0]
    late = run.t >= settle_s
    W_err = run.internals["W_hat"][-1].ravel() - example.system.W.ravel()
    return {
        "max_abs_e_x1": float(np.abs(e_x1).max()),
        "rms_e_x1": float(np.sqrt(np.mean(e_x1**2))),
        "max_abs_e_x1_after_settle": float(np.abs(e_x1[late]).max()),
        "max_abs_e_m1": float(np.abs(run.internals["e_m"][:, 0]).max()),
        "max_abs_e": float(np.abs(run.internals["e"]).max()),
        "rms_unmatched_error": float(np.sqrt(np.mean((est_du - true_du)[late] ** 2))),
        "max_abs_unmatched_error": float(np.abs(est_du - true_du)[late].max()),
        "max_abs_unmatched": float(np.abs(true_du).max()),
        "rms_matched_error": float(np.sqrt(np.mean((est_d - true_d)[late] ** 2))),
        "final_W_hat": [float(w) for w in run.internals["W_hat"][-1].ravel()],
        "final_W_error_norm": float(np.linalg.norm(W_err)),
        "max_abs_u": float(np.abs(run.u).max()),
        "max_abs_z": float(np.abs(run.internals["z"]).max()),
        "settle_s": settle_s,
    }


def _plots(example: CGExample, runs: dict[str, Run], out_dir: Path) -> list[Path]:
    import matplotlib.pyplot as plt

    paths = []
    key = example.key
    # Fig 5.2 / 5.3: nominal and standard MRAC
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax, name, label in zip(axes, ("nominal", "mrac"),
                               ("nominal law (Eq 5.5)", "standard MRAC (Eq 2.10)"),
                               strict=True):
        run = runs[name]
        for i in range(example.system.n):
            ax.plot(run.t, run.x[:, i], label=f"x{i + 1}")
        ax.plot(run.t, run.x_r[:, 0], "k--", label="x_r1")
        end = f"diverged at {run.diverged_at:.2f} s" if run.diverged_at is not None \
            else "bounded"
        ax.set_title(f"{example.title}: {label}, {end}")
        ax.set_ylim(-10, 10)
        ax.grid(True)
        ax.legend(loc="upper left")
    axes[-1].set_xlabel("t [s]")
    paths.append(save_figure(fig, out_dir / f"{key}_nominal_mrac.png"))

    run = runs["cg_mrac"]
    # Fig 5.5 / 5.6 (5.11 / 5.12): tracking, control, errors
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    axes[0].plot(run.t, run.r, "k:", label="r")
    axes[0].plot(run.t, run.x_r[:, 0], "k--", label="y_r = x_r1")
    axes[0].plot(run.t, run.x[:, 0], label="y = x1")
    axes[0].set_title(f"{example.title}: CG-MRAC tracking")
    axes[1].plot(run.t, run.u[:, 0], label="u")
    axes[1].plot(run.t, run.internals["z"][:, 0], label="z")
    for i in range(example.system.n):
        axes[2].plot(run.t, run.internals["e"][:, i], label=f"e{i + 1}")
    axes[2].plot(run.t, run.internals["e_m"][:, 0], "k", label="e_m1")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True)
        ax.legend(loc="upper right")
    paths.append(save_figure(fig, out_dir / f"{key}_tracking.png"))

    # Fig 5.7 / 5.8 (5.13 / 5.14): weights
    fig, axes = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    W = run.internals["W_hat"][:, :, 0]
    for i in range(W.shape[1]):
        line, = axes[0].plot(run.t, W[:, i], label=f"W_hat[{example.phi.names[i]}]")
        axes[0].axhline(example.system.W[i, 0], color=line.get_color(), ls="--")
    axes[0].set_title("matched weights (dashed: true W)")
    axes[1].plot(run.t, run.internals["W_u_hat"][:, :, 0])
    axes[1].set_title("unmatched weights W_u_hat")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True)
    axes[0].legend(loc="upper right", fontsize=7)
    paths.append(save_figure(fig, out_dir / f"{key}_weights.png"))

    # Fig 5.9 / 5.15: uncertainties
    true_du = [example.system.unmatched(x)[0] for x in run.x]
    true_d = [example.system.matched(x)[0] for x in run.x]
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    axes[0].plot(run.t, true_d, "k--", label="Delta (true)")
    axes[0].plot(run.t, run.internals["Delta_hat"][:, 0], label="W_hat^T phi")
    axes[0].set_title("matched uncertainty")
    axes[1].plot(run.t, true_du, "k--", label="Delta_u (true)")
    axes[1].plot(run.t, run.internals["Delta_u_hat"][:, 0], label="W_u_hat^T psi")
    axes[1].set_title("unmatched uncertainty")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True)
        ax.legend(loc="upper right")
    paths.append(save_figure(fig, out_dir / f"{key}_uncertainty.png"))
    return paths


def run_example(ctx: ExampleContext, example: CGExample, section: str) -> ExampleResult:
    """Run the three laws, collect the figures, plot, and write the report section."""
    runs: dict[str, Run] = {}
    for name in LAWS:
        runs[name] = simulate(example, name, record=CG_RECORD if name == "cg_mrac" else ())
        run = runs[name]
        state = (f"diverged at {run.diverged_at:.2f} s" if run.diverged_at is not None
                 else f"bounded, max |x| = {run.max_abs_x:.3f}")
        ctx.progress(f"{name}: {state}")
    cg = cg_figures(example, runs["cg_mrac"])
    figures = {
        "max_abs_x": {name: runs[name].max_abs_x for name in LAWS},
        "diverged_at_s": {name: runs[name].diverged_at for name in LAWS},
        "cg_mrac": cg,
        "t_final_s": example.t_final,
    }
    how = {
        "max_abs_x": (f"max over the run of |x_i|, x0 = 0, {example.t_final:g} s at "
                      f"{1 / example.dt:g} Hz; Infinity when a state passed "
                      f"{DIVERGENCE_BOUND:g} or a number went non-finite (run stopped)"),
        "diverged_at_s": "time at which the divergence test fired (null: bounded)",
        "cg_mrac.max_abs_e_x1": "max |x1 - x_r1| over the CG-MRAC run",
        "cg_mrac.rms_unmatched_error": ("RMS of W_u_hat^T psi(x) - Delta_u(x) along the "
                                        "trajectory after settle_s"),
        "command": (f"square wave +-{example.amplitude:g}, period {example.period_s:g} s, "
                    f"through a first-order filter of {example.command_filter:g} rad/s "
                    "(amplitude and period not given in the text)"),
        **{f"choice.{k}": v for k, v in example.notes.items()},
    }
    plots = _plots(example, runs, ctx.out_dir)
    fmt = {name: ("diverged" if runs[name].diverged_at is not None
                  else f"{runs[name].max_abs_x:.3f}") for name in LAWS}
    report = "\n".join([
        f"## {section}",
        "",
        "| law | max abs x | diverged at |",
        "| --- | --- | --- |",
        *[f"| {name} | {fmt[name]} | "
          f"{'-' if runs[name].diverged_at is None else f'{runs[name].diverged_at:.2f} s'} |"
          for name in LAWS],
        "",
        f"CG-MRAC: max |x1 - x_r1| = {cg['max_abs_e_x1']:.4f} "
        f"(RMS {cg['rms_e_x1']:.4f}), max |e_m1| = {cg['max_abs_e_m1']:.4f}; "
        f"unmatched estimate RMS error {cg['rms_unmatched_error']:.4f} "
        f"(|Delta_u| up to {cg['max_abs_unmatched']:.3f}); final |W_hat - W| = "
        f"{cg['final_W_error_norm']:.4f}.",
        "",
        f"Command: {how['command']}.",
        "",
        *[f"![{p.stem}]({p.name})" for p in plots],
    ])
    return ExampleResult(figures=figures, how=how, report_md=report, plots=plots)


def run(ctx: ExampleContext) -> ExampleResult:
    return run_example(ctx, second_order_example(), "CG-MRAC, second-order system (5.6.1)")
