"""Section 3.4: the wing rock with nominal, standard MRAC, CMRAC and IR-MRAC (Table 3.1 gains).

(a) no delay: tracking and weight convergence (Figs 3.2-3.5); (b) the input time-delay margin of
each adaptive law by bisection (Table 3.1); (c) Fig 3.6, td = 0.28 s.

The thesis does not give its reference command. Used here (``REFERENCE``): a square wave of
+-1 rad roll angle with a 20 s period (10 s up, 10 s down), starting at +1 rad at t = 0. Its
step responses sweep x1 over [-1, 1] with large roll rates, which excites all five basis
functions (the weights converge, Fig 3.5), and at 1 rad the regressors x1^3, |x1| x2 matter.
The margins depend strongly on the command and its amplitude (INDEX.md).

Every law's filters are fed ``plant.applied_mean``, the input the plant actually received
after the delay (INDEX.md: IR-MRAC's delay-margin advantage exists only then).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from companion.control.bases import FunctionBasis
from companion.control.cmrac import CMRACGains
from companion.control.design import Design
from companion.control.ir_mrac import IRMRACGains
from companion.control.law import Law
from companion.control.mrac import MRACGains
from companion.control.registry import NominalGains, build_law
from companion.control.validation import NonFiniteError
from mission.examples import save_figure
from plant_bridge.thesis_plants import wing_rock as plant_model

KEY = "wing_rock"
LAWS = ("nominal", "mrac", "cmrac", "ir_mrac")
ADAPTIVE = ("mrac", "cmrac", "ir_mrac")
LABELS = {"nominal": "nominal (Eq 2.4)", "mrac": "standard MRAC (Eq 2.10)",
          "cmrac": "CMRAC (Eq 2.16)", "ir_mrac": "IR-MRAC (Eq 3.4)"}
# Table 3.1 gains
GAMMA, GAMMA_1, GAMMA_C, GAMMA_2, GAMMA_M = 10.0, 1.0, 1.0, 40.0, 20.0
TABLE_3_1_S = {"mrac": 0.0865, "cmrac": 0.1241, "ir_mrac": 0.2872}
FIG_3_6_DELAY_S = 0.28

# Divergence criterion of the delay-margin search (documented in the report)
STATE_BOUND = 10.0       # |x1| (rad) or |x2| (rad/s) beyond this: diverged
SETTLE_WINDOW_S = 5.0    # the last 5 s of a run, 5-10 s after the square wave's last step
SETTLED_ERROR_MAX = 0.05  # e RMS there above this: the loop has not settled (oscillation)


def square_wave(amplitude: float = 1.0, period_s: float = 20.0) -> Callable[[float], np.ndarray]:
    """r(t) = +amplitude for the first half of each period, -amplitude for the second."""
    def r(t: float) -> np.ndarray:
        return np.array([amplitude if (t % period_s) < 0.5 * period_s else -amplitude])
    return r


REFERENCE = square_wave(1.0, 20.0)
REFERENCE_TEXT = "square wave +-1 rad, period 20 s (r = +1 on [0, 10) s, -1 on [10, 20) s, ...)"


def build_design() -> Design:
    """A, B of 3.4 with K_x = [2.46 2.22], K_r = 2.46, Q = I (P from Eq 2.3)."""
    return Design(plant_model.A, plant_model.B, plant_model.K_X, plant_model.K_R, plant_model.Q)


def build_basis() -> FunctionBasis:
    return FunctionBasis(plant_model.regressor_functions(), plant_model.BASIS_NAMES)


def table_3_1_gains() -> dict[str, object]:
    """Each law's gains dataclass at Table 3.1's values, omega_f = 8 rad/s."""
    wf = plant_model.OMEGA_F
    return {"nominal": NominalGains(), "mrac": MRACGains(GAMMA),
            "cmrac": CMRACGains(GAMMA, GAMMA_C, wf),
            "ir_mrac": IRMRACGains(GAMMA, GAMMA_1, GAMMA_2, GAMMA_M, wf)}


def make_law(name: str, discretization: str = "implicit") -> Law:
    """The law ``name`` at the Table 3.1 gains, omega_f = 8 rad/s, 100 Hz (the filtered laws
    with the given ``discretization``)."""
    options = {"discretization": discretization} if name in ("cmrac", "ir_mrac") else {}
    return build_law(name, build_design(), build_basis(), plant_model.DT,
                     table_3_1_gains().get(name), **options)


@dataclass
class Run:
    """One closed-loop simulation, sampled at 100 Hz (arrays cut where it diverged)."""

    law: str
    delay_s: float
    t: np.ndarray
    x: np.ndarray
    x_r: np.ndarray
    r: np.ndarray
    u: np.ndarray            # commanded
    u_applied: np.ndarray    # mean applied over each interval (after the delay)
    W_hat: np.ndarray | None
    Delta: np.ndarray        # true uncertainty at x
    Delta_hat: np.ndarray | None
    Delta_f: np.ndarray | None
    Delta_f_hat: np.ndarray | None
    diverged: bool
    reason: str
    peak_abs_x: float        # max |x| over every state reached, the diverging one included

    @property
    def e(self) -> np.ndarray:
        return self.x_r - self.x

    def window(self, seconds: float) -> slice:
        return slice(max(0, len(self.t) - int(round(seconds / plant_model.DT))), len(self.t))

    def tracking_rms(self, seconds: float | None = None) -> float:
        e = self.e if seconds is None else self.e[self.window(seconds)]
        return float(np.sqrt(np.mean(np.sum(e**2, axis=1)))) if len(e) else float("inf")

    def weight_error_rel(self) -> float:
        if self.W_hat is None or not len(self.W_hat):
            return float("nan")
        W = plant_model.TRUE_WEIGHTS
        return float(np.linalg.norm(self.W_hat[-1] - W) / np.linalg.norm(W))

    @property
    def max_abs_x(self) -> float:
        return self.peak_abs_x


def simulate(law_name: str, duration_s: float, delay_s: float = 0.0,
             reference: Callable[[float], np.ndarray] = REFERENCE,
             discretization: str = "implicit", substeps: int = 10,
             feed_applied: bool = True) -> Run:
    """Run ``law_name`` on the wing rock with an input delay; stops when |x| > STATE_BOUND.

    ``feed_applied=False`` feeds the law the input it commanded instead of the one the plant
    received after the delay (the wrong wiring INDEX.md warns about), for comparison."""
    law = make_law(law_name, discretization)
    plant = plant_model.make_plant(delay_s=delay_s, substeps=substeps)
    steps = int(round(duration_s / plant_model.DT))
    rows: dict[str, list] = {k: [] for k in ("t", "x", "x_r", "r", "u", "ua", "W", "Dh", "Df",
                                             "Dfh", "D")}
    x, u_applied = plant.x.copy(), np.zeros(1)
    diverged, reason, peak = False, "bounded", 0.0
    for k in range(steps):
        t = k * plant_model.DT
        r = reference(t)
        try:
            u = law.step(x, r, u_applied)
        except NonFiniteError as exc:
            diverged, reason = True, f"non-finite in the law at t={t:.2f} s: {exc}"
            break
        inner = law.internals()
        rows["t"].append(t)
        rows["x"].append(x)
        rows["x_r"].append(inner["x_r"])
        rows["r"].append(r)
        rows["u"].append(u)
        rows["ua"].append(u_applied)
        rows["D"].append(plant_model.uncertainty(x))
        if "W_hat" in inner:
            rows["W"].append(inner["W_hat"][:, 0])
            rows["Dh"].append(inner["Delta_hat"][0])
        if "Delta_f" in inner:
            rows["Df"].append(inner["Delta_f"][0])
            rows["Dfh"].append(inner["Delta_f_hat"][0])
        try:
            x = plant.step(u)
        except FloatingPointError as exc:
            diverged, reason, peak = True, str(exc), float("inf")
            break
        u_applied = plant.applied_mean if feed_applied else u
        peak = max(peak, float(np.abs(x).max()))
        if np.abs(x).max() > STATE_BOUND:
            diverged, reason = True, f"|x| > {STATE_BOUND} at t={t + plant_model.DT:.2f} s"
            break

    def arr(key: str, width: int | None = None):
        if not rows[key]:
            return None if width is None else np.zeros((0, width))
        return np.array(rows[key], dtype=float)

    return Run(law_name, delay_s, arr("t", 1).reshape(-1), arr("x", 2), arr("x_r", 2),
               arr("r", 1), arr("u", 1), arr("ua", 1), arr("W"), arr("D", 1).reshape(-1),
               arr("Dh"), arr("Df"), arr("Dfh"), diverged, reason, peak)


def judge(run: Run) -> tuple[bool, str]:
    """(stable, why). Unstable: the run diverged (|x| > STATE_BOUND or non-finite), or it has
    not settled: the e RMS over the last SETTLE_WINDOW_S exceeds SETTLED_ERROR_MAX. With the
    square-wave command and a run that ends on a half period, that window is 5-10 s after the
    last step, where a stable loop has settled whatever its delay; a growing or sustained
    oscillation (the slow instability of MRAC near its margin) fails it."""
    if run.diverged:
        return False, run.reason
    e_rms = run.tracking_rms(SETTLE_WINDOW_S)
    if e_rms > SETTLED_ERROR_MAX:
        return False, (f"not settled: e RMS {e_rms:.3f} over the last {SETTLE_WINDOW_S:g} s "
                       f"> {SETTLED_ERROR_MAX:g}")
    return True, f"settled: e RMS {e_rms:.4f} over the last {SETTLE_WINDOW_S:g} s"


def is_stable(law_name: str, delay_s: float, duration_s: float, substeps: int = 10,
              reference: Callable[[float], np.ndarray] = REFERENCE) -> bool:
    return judge(simulate(law_name, duration_s, delay_s, reference, substeps=substeps))[0]


def delay_margin(law_name: str, duration_s: float = 60.0, lo: float = 0.0, hi: float = 0.6,
                 tol_s: float = 0.002, substeps: int = 10,
                 progress: Callable[[str], None] | None = None,
                 reference: Callable[[float], np.ndarray] = REFERENCE) -> float:
    """The largest td judged stable, by bisection on [lo, hi] to ``tol_s`` (assumes a single
    stable-to-unstable transition in td; lo must be stable). Returns hi if hi is stable.
    ``duration_s`` should end on a half period of the square wave (see ``judge``)."""
    if not is_stable(law_name, lo, duration_s, substeps, reference):
        return lo
    if is_stable(law_name, hi, duration_s, substeps, reference):
        return hi
    while hi - lo > tol_s:
        mid = 0.5 * (lo + hi)
        stable = is_stable(law_name, mid, duration_s, substeps, reference)
        if progress:
            progress(f"{law_name} td={mid:.4f} s: {'stable' if stable else 'unstable'}")
        lo, hi = (mid, hi) if stable else (lo, mid)
    return lo


# --- plots ---------------------------------------------------------------------------------

def _plot_tracking(runs: dict[str, Run], path: Path, title: str) -> Path:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    first = max(runs.values(), key=lambda run: len(run.t))  # diverged runs stop early
    for i, label in enumerate(("x1 roll angle (rad)", "x2 roll rate (rad/s)")):
        axes[i].plot(first.t, first.x_r[:, i], "k--", lw=1.2, label="reference model x_r")
        for name, run in runs.items():
            axes[i].plot(run.t, run.x[:, i], lw=1.0, label=LABELS[name])
        axes[i].set_ylabel(label)
        axes[i].grid(True, alpha=0.3)
        lim = 3.0 * max(1.0, float(np.abs(first.x_r).max()))
        axes[i].set_ylim(-lim, lim)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(title)
    return save_figure(fig, path)


def _plot_control_error(run: Run, path: Path, title: str) -> Path:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    axes[0].plot(run.t, run.u[:, 0], lw=1.0)
    axes[0].set_ylabel("u (aileron)")
    axes[1].plot(run.t, np.linalg.norm(run.e, axis=1), lw=1.0)
    axes[1].set_ylabel("||e||")
    axes[1].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    return save_figure(fig, path)


def _plot_weights(runs: dict[str, Run], path: Path, title: str) -> Path:
    import matplotlib.pyplot as plt

    names = [n for n in runs if runs[n].W_hat is not None]
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 2.6 * len(names)), sharex=True,
                             squeeze=False)
    for ax, name in zip(axes[:, 0], names, strict=True):
        run = runs[name]
        for j, wname in enumerate(plant_model.BASIS_NAMES):
            line, = ax.plot(run.t, run.W_hat[:, j], lw=1.0, label=f"W_hat[{wname}]")
            ax.axhline(plant_model.TRUE_WEIGHTS[j], color=line.get_color(), ls="--", lw=0.9)
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=5, loc="upper right")
    axes[-1, 0].set_xlabel("t (s)  (dashed: true weights W)")
    fig.suptitle(title)
    return save_figure(fig, path)


def _plot_uncertainty(run: Run, path: Path, title: str) -> Path:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot(run.t, run.Delta, "k", lw=1.0, label="Delta(x) (true)")
    if run.Delta_hat is not None:
        ax.plot(run.t, run.Delta_hat, lw=1.0, label="Delta_hat = W_hat^T phi")
    if run.Delta_f is not None:
        ax.plot(run.t, run.Delta_f, lw=1.0, label="Delta_f (Eq 2.14, from filters)")
        ax.plot(run.t, run.Delta_f_hat, "--", lw=1.0, label="Delta_f_hat = W_hat^T phi_f")
    ax.set_xlabel("t (s)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle(title)
    return save_figure(fig, path)


# --- the example ---------------------------------------------------------------------------

NO_DELAY_S = 100.0
SENSITIVITY_AMPLITUDES = (0.5, 1.5)
COMMANDED_FEED_DELAYS_S = (0.05, 0.1, 0.15)
MARGIN_RUN_S = 60.0
FIG_3_6_S = 60.0


def run(ctx) -> object:
    from mission.examples.context import ExampleResult

    figures: dict = {}
    how: dict[str, str] = {}
    plots: list[Path] = []
    out = Path(ctx.out_dir)

    # (a) no delay
    runs = {}
    for name in LAWS:
        runs[name] = simulate(name, NO_DELAY_S)
        rr = runs[name]
        werr = "" if rr.W_hat is None else f", weight error {rr.weight_error_rel():.2e}"
        ctx.progress(f"no delay {name}: e RMS {rr.tracking_rms():.4f}, final |e| "
                     f"{np.linalg.norm(rr.e[-1]):.2e}{werr}")
    figures["weight_error_rel"] = {n: runs[n].weight_error_rel() for n in ADAPTIVE}
    figures["tracking_rms"] = {n: runs[n].tracking_rms() for n in LAWS}
    figures["tracking_rms_last_10s"] = {n: runs[n].tracking_rms(10.0) for n in LAWS}
    figures["tracking_error_final"] = {n: float(np.linalg.norm(runs[n].e[-1])) for n in LAWS}
    figures["nominal_tracking_rms"] = runs["nominal"].tracking_rms()
    how["weight_error_rel"] = (f"||W - W_hat(T)|| / ||W|| at T = {NO_DELAY_S:g} s, no delay, "
                               f"r = {REFERENCE_TEXT}")
    how["tracking_rms"] = f"RMS of ||x_r - x|| over the {NO_DELAY_S:g} s run, no delay"
    how["tracking_rms_last_10s"] = "the same over the last 10 s"
    how["tracking_error_final"] = "||x_r - x|| at the end of the no-delay run"
    how["nominal_tracking_rms"] = "nominal law (Eq 2.4), RMS of ||x_r - x||, no delay"
    plots.append(_plot_tracking({"nominal": runs["nominal"]}, out / "wing_rock_fig3_2.png",
                                "Fig 3.2: nominal controller, no delay"))
    plots.append(_plot_tracking({"ir_mrac": runs["ir_mrac"]}, out / "wing_rock_fig3_3.png",
                                "Fig 3.3: IR-MRAC tracking, no delay"))
    plots.append(_plot_control_error(runs["ir_mrac"], out / "wing_rock_fig3_4.png",
                                     "Fig 3.4: IR-MRAC control input and tracking error"))
    plots.append(_plot_weights({n: runs[n] for n in ADAPTIVE}, out / "wing_rock_fig3_5.png",
                               "Fig 3.5: weights (dashed: true W), no delay"))
    plots.append(_plot_uncertainty(runs["ir_mrac"], out / "wing_rock_uncertainty.png",
                                   "IR-MRAC: uncertainty estimate vs filtered uncertainty"))

    # (b) delay margins
    margins = {}
    for name in ADAPTIVE:
        margins[name] = delay_margin(name, MARGIN_RUN_S, progress=ctx.progress)
        ctx.progress(f"delay margin {name}: {margins[name]:.4f} s "
                     f"(Table 3.1: {TABLE_3_1_S[name]:.4f} s)")
    figures["delay_margin_s"] = margins
    figures["table_3_1_s"] = dict(TABLE_3_1_S)
    how["delay_margin_s"] = (
        f"bisection over td in [0, 0.6] s to 2 ms; each td a {MARGIN_RUN_S:g} s run with "
        f"r = {REFERENCE_TEXT}; unstable if |x1| or |x2| > {STATE_BOUND:g} or non-finite, or "
        f"if the e RMS over the last {SETTLE_WINDOW_S:g} s (5-10 s after the last step) "
        f"exceeds {SETTLED_ERROR_MAX:g}; filters fed the applied (delayed) input")
    how["table_3_1_s"] = "Table 3.1 of the thesis, printed values"

    # (b') how much the margins depend on the command's amplitude (the thesis gives none)
    sensitivity: dict[str, dict[str, float]] = {}
    for amplitude in SENSITIVITY_AMPLITUDES:
        key = f"amplitude_{amplitude:g}_rad"
        sensitivity[key] = {}
        for name in ADAPTIVE:
            sensitivity[key][name] = delay_margin(name, MARGIN_RUN_S, tol_s=0.005,
                                                  reference=square_wave(amplitude, 20.0))
            ctx.progress(f"delay margin {name}, square wave +-{amplitude:g} rad: "
                         f"{sensitivity[key][name]:.3f} s")
    figures["delay_margin_s_vs_amplitude"] = sensitivity
    how["delay_margin_s_vs_amplitude"] = (
        "the same bisection (to 5 ms) with the square wave's amplitude changed, period 20 s")

    # (b'') the same laws with the filters fed the commanded input instead of the applied one
    wrong_feed: dict[str, dict[str, bool]] = {}
    for name in ("cmrac", "ir_mrac"):
        wrong_feed[name] = {}
        for td in COMMANDED_FEED_DELAYS_S:
            wrong_feed[name][f"{td:g}"] = judge(simulate(name, MARGIN_RUN_S, td,
                                                         feed_applied=False))[0]
        ctx.progress(f"filters fed the commanded input, {name}: stable at "
                     f"{wrong_feed[name]}")
    figures["stable_with_commanded_input_feed"] = wrong_feed
    how["stable_with_commanded_input_feed"] = (
        "stability verdict (the margin criterion) per td when the law is fed the input it "
        "commanded rather than plant.applied_mean (after the delay)")

    # (c) Fig 3.6
    delayed = {}
    for name in ADAPTIVE:
        delayed[name] = simulate(name, FIG_3_6_S, FIG_3_6_DELAY_S)
        stable, why = judge(delayed[name])
        ctx.progress(f"td={FIG_3_6_DELAY_S} s {name}: {why}")
    figures["fig_3_6_max_abs_x"] = {n: delayed[n].max_abs_x for n in ADAPTIVE}
    figures["fig_3_6_diverged"] = {n: not judge(delayed[n])[0] for n in ADAPTIVE}
    figures["fig_3_6_settled_error_rms"] = {n: delayed[n].tracking_rms(SETTLE_WINDOW_S)
                                            for n in ADAPTIVE}
    how["fig_3_6_max_abs_x"] = (f"max |x| over a {FIG_3_6_S:g} s run at td = "
                                f"{FIG_3_6_DELAY_S} s (runs stop once |x| > {STATE_BOUND:g})")
    how["fig_3_6_diverged"] = "the delay-margin criterion applied to the td = 0.28 s run"
    how["fig_3_6_settled_error_rms"] = (f"e RMS over the last {SETTLE_WINDOW_S:g} s of the "
                                        "td = 0.28 s run (of what a diverged run reached)")
    plots.append(_plot_tracking(delayed, out / "wing_rock_fig3_6.png",
                                f"Fig 3.6: td = {FIG_3_6_DELAY_S} s"))

    report = _report(figures)
    return ExampleResult(figures=figures, how=how, report_md=report, plots=plots)


def _report(fig: dict) -> str:
    rows = "\n".join(
        f"| {LABELS[n]} | {fig['delay_margin_s'][n]:.4f} | {fig['table_3_1_s'][n]:.4f} |"
        for n in ADAPTIVE)
    w = fig["weight_error_rel"]
    f36 = fig["fig_3_6_diverged"]
    dm = fig["delay_margin_s"]
    ordered = dm["mrac"] < dm["cmrac"] < dm["ir_mrac"]
    ratio = dm["ir_mrac"] / dm["mrac"] if dm["mrac"] > 0 else float("inf")
    wf = {n: " / ".join(str(v) for v in d.values())
          for n, d in fig["stable_with_commanded_input_feed"].items()}
    sens = "; ".join(
        f"+-{key.split('_')[1]} rad: " + " / ".join(f"{v:.3f}" for v in margins.values())
        + " s (MRAC / CMRAC / IR-MRAC)"
        for key, margins in fig["delay_margin_s_vs_amplitude"].items())
    return f"""## Wing rock (3.4): MRAC, CMRAC, IR-MRAC

Reference command (not given in the thesis): {REFERENCE_TEXT}. Gains of Table 3.1, 100 Hz,
filters fed the input applied at the plant. IR-MRAC's update is discretized implicitly in its
terms linear in W_hat (see companion/control/ir_mrac.py); an explicit Euler step diverges.

No delay, 100 s: final weight error ||W - W_hat|| / ||W||: MRAC {w['mrac']:.4f}, CMRAC
{w['cmrac']:.4f}, IR-MRAC {w['ir_mrac']:.2e}. Tracking error RMS: nominal
{fig['tracking_rms']['nominal']:.4f}, MRAC {fig['tracking_rms']['mrac']:.4f}, CMRAC
{fig['tracking_rms']['cmrac']:.4f}, IR-MRAC {fig['tracking_rms']['ir_mrac']:.4f}.

Input time-delay margins (bisection to 2 ms, 60 s runs; unstable: |x| > {STATE_BOUND:g}, or the
error RMS over the last {SETTLE_WINDOW_S:g} s, 5-10 s after the last step, above
{SETTLED_ERROR_MAX:g}: the loop has not settled):

| law | margin found (s) | Table 3.1 (s) |
| --- | --- | --- |
{rows}

The margins depend on the command and its amplitude, which the thesis does not give, and on
the instability criterion (MRAC near its margin grows slowly, so a longer run lowers its
margin); no single reading of the text reproduces all three printed values (INDEX.md). Same
search with the square wave's amplitude changed: {sens}. The claim to reproduce is the
ordering MRAC < CMRAC < IR-MRAC and a large IR-MRAC advantage over standard MRAC; here:
ordering {"holds" if ordered else "does NOT hold"}, IR-MRAC / MRAC margin ratio {ratio:.2f}
(Table 3.1: {TABLE_3_1_S['ir_mrac'] / TABLE_3_1_S['mrac']:.2f}).

Fed the commanded input instead of the applied one (stable at td = 0.05 / 0.1 / 0.15 s):
CMRAC {wf['cmrac']}, IR-MRAC {wf['ir_mrac']}: IR-MRAC's advantage needs the applied input.

Fig 3.6 (td = 0.28 s): diverged or not tracking: MRAC {f36['mrac']}, CMRAC {f36['cmrac']},
IR-MRAC {f36['ir_mrac']}; max |x|: MRAC {fig['fig_3_6_max_abs_x']['mrac']:.2f}, CMRAC
{fig['fig_3_6_max_abs_x']['cmrac']:.2f}, IR-MRAC {fig['fig_3_6_max_abs_x']['ir_mrac']:.2f}.
"""
