"""Thesis 4.3.2: the roll of Eq 4.23 with an augmented integrator, Lambda = 0.2.

``[p, x_i]' = [[L_p, 0], [-1, 0]] [p, x_i] + [L_delta, 0]^T Lambda [u + Delta(p)] + [0, 1]^T r``,
nominal ``u_n = -K_x p + K_i x_i`` with K_x = 1.5, K_i = 3 (so K = [1.5, -3], K_r = 0, the
command entering through the integrator: E_r = [0, 1]^T), reference model Eq 4.25.

Compared as in 4.3.2: standard MRAC with Gamma = 10 and 1000 (Fig 4.7), the nominal law
(Fig 4.8), standard MRAC with Gamma = 1 (Figs 4.9-4.10), CMRAC (Eq 2.19, Figs 4.11-4.12) and
IR-CMRAC (Eq 4.21, Figs 4.13-4.15), Table 4.2's gains, omega_f = 1 rad/s.

Not given in the text, chosen here: Q = 2 I (4.3.1 uses Q = 2), the command (the staircase of
``roll_lambda``), the horizon (100 s), x0 = 0, the projection bounds (those of roll_lambda).
"""

from __future__ import annotations

import numpy as np

from companion.control.cmrac_lambda import ideal_weights
from companion.control.design import Design
from mission.examples import save_figure
from mission.examples.context import ExampleContext, ExampleResult
from mission.examples.roll_lambda import (
    DT,
    T_FINAL,
    AggregatedNames,
    RollBasis,
    Trace,
    control_activity,
    estimate_figures,
    make_law,
    plot_comparison,
    simulate,
    staircase,
    tracking_figures,
)
from plant_bridge.thesis_plants.roll import (
    LAMBDA_LOSS,
    W_TRUE,
    RollWithIntegrator,
    roll_integrator_matrices,
)

KEY = "roll_integrator"
K_X, K_I = 1.5, 3.0
CASES = ("nominal", "std_mrac_gamma10", "std_mrac_gamma1000", "std_mrac", "cmrac", "ir_cmrac")


def integrator_design() -> Design:
    """4.3.2: K = [K_x, -K_i], K_r = 0, E_r = [0; 1] (Eq 4.25), Q = 2 I."""
    A, B, E_r = roll_integrator_matrices()
    return Design(A, B, K_x=[[K_X, -K_I]], K_r=[[0.0]], Q=2.0 * np.eye(2), E_r=E_r)


def case_law(case: str, design: Design, basis: RollBasis):
    if case.startswith("std_mrac_gamma"):
        return make_law("std_mrac", design, basis, Gamma=float(case.removeprefix(
            "std_mrac_gamma")))
    return make_law(case, design, basis)


def run_integrator(case: str, T: float = T_FINAL, substeps: int = 4) -> Trace:
    """One case of 4.3.2 on the integrator-augmented roll, Lambda = 0.2, from rest."""
    design, basis = integrator_design(), RollBasis()
    plant = RollWithIntegrator(LAMBDA_LOSS, W_TRUE, 0.0, DT, substeps)
    trace = simulate(case_law(case, design, basis), lambda u, r: plant.step(u, r), plant.x,
                     lambda: plant.applied_mean, staircase, T)
    trace.law = case
    return trace


def _plot_gamma(traces: dict[str, Trace], ctx: ExampleContext):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for case in ("std_mrac_gamma10", "std_mrac_gamma1000"):
        tr = traces[case]
        axes[0].plot(tr.t, tr.x[:, 0], lw=0.9, label=case)
        axes[1].plot(tr.t, tr.u[:, 0], lw=0.7, label=case)
    tr = traces["std_mrac_gamma10"]
    axes[0].plot(tr.t, tr.x_r[:, 0], "k--", lw=1, label="x_r")
    axes[0].set_ylabel("p")
    axes[1].set_ylabel("u")
    axes[0].legend(fontsize=7)
    axes[1].legend(fontsize=7)
    axes[1].set_xlabel("t (s)")
    fig.suptitle("roll with integrator: standard MRAC, Gamma = 10 vs 1000 (Fig 4.7)")
    path = ctx.out_dir / "roll_integrator_std_mrac_gamma.png"
    return save_figure(fig, path)


def run(ctx: ExampleContext) -> ExampleResult:
    design = integrator_design()
    W_true = ideal_weights(design, LAMBDA_LOSS, W_TRUE)
    traces: dict[str, Trace] = {}
    figures: dict = {"W_true": W_true.ravel().tolist(), "lambda_true": LAMBDA_LOSS}
    for case in CASES:
        traces[case] = tr = run_integrator(case)
        fig = {**tracking_figures(tr), **estimate_figures(tr, W_true, LAMBDA_LOSS),
               "control_activity": control_activity(tr), "diverged_at_s": tr.diverged_at}
        figures[case] = fig
        ctx.progress(f"{case}: tracking RMS {fig['tracking_rms']:.4f}, mean |du/dt| "
                     f"{fig['control_activity']:.2f}"
                     + (f", Lambda_hat {fig['lambda_hat_final']:.4f}"
                        if case in ("cmrac", "ir_cmrac") else "")
                     + (f", |W~| {fig['weight_error_final']:.4f}"
                        if "weight_error_final" in fig else ""))
    figures["lambda_hat"] = {n: figures[n]["lambda_hat_final"] for n in ("cmrac", "ir_cmrac")}
    figures["weight_error"] = {n: figures[n]["weight_error_final"]
                               for n in CASES if "weight_error_final" in figures[n]}
    figures["tracking_rms"] = {n: figures[n]["tracking_rms"] for n in CASES}
    figures["control_activity"] = {n: figures[n]["control_activity"] for n in CASES}
    main = {k: traces[k] for k in ("nominal", "std_mrac", "cmrac", "ir_cmrac")}
    plots = plot_comparison(main, W_true, ctx.out_dir, "roll_integrator", "p",
                  AggregatedNames.roll_integrator, LAMBDA_LOSS)
    plots.append(_plot_gamma(traces, ctx))
    how = {
        "tracking_rms": "RMS of x_r1 - p over 100 s at 100 Hz, Table 4.2 gains (std_mrac: "
                        "Gamma = 1), staircase roll-rate command, Q = 2 I",
        "control_activity": "mean |u_k - u_{k-1}| / dt over the run (1/s)",
        "lambda_hat": "final Lambda_hat (true 0.2)",
        "weight_error": "Frobenius norm of W_hat - W at 100 s, W = [Lambda^-1 K, "
                        "-Lambda^-1 K_r, w] (Eq 4.4)",
    }
    f = figures
    activity_ratio = (f["std_mrac_gamma1000"]["control_activity"]
                      / f["std_mrac_gamma10"]["control_activity"])
    figures["std_mrac_activity_ratio_1000_vs_10"] = activity_ratio
    rows = [f"| {c} | {f[c]['tracking_rms']:.4f} | {f[c]['tracking_rms_last20pct']:.4f} | "
            f"{f[c]['control_activity']:.2f} | "
            + (f"{f[c]['lambda_hat_final']:.4f}" if c in ("cmrac", "ir_cmrac") else "-")
            + " | " + (f"{f[c]['weight_error_final']:.4f}" if "weight_error_final" in f[c]
                       else "-") + " |" for c in CASES]
    report = "\n".join([
        "## Roll with integrator, Lambda = 0.2 (thesis 4.3.2)",
        "",
        "| case | tracking RMS | last 20 % | mean abs du/dt | Lambda_hat | weight error |",
        "| --- | --- | --- | --- | --- | --- |",
        *rows,
        "",
        "Standard MRAC at Gamma = 1000 tracks better than at Gamma = 10 here, with "
        f"high-frequency oscillations in u and {activity_ratio:.1f} times the control "
        "activity; CMRAC's e_Y RMS after 10 s is "
        f"{f['cmrac']['e_Y_rms_after_10s']:.4f} while its weights stay far from W; IR-CMRAC "
        "identifies Lambda and W.",
    ])
    return ExampleResult(figures=figures, how=how, report_md=report, plots=plots)
