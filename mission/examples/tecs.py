"""6.4: the adaptive energy-based longitudinal controller on the chapter 6 UAV, four cases
(nominal without / with the Eq 6.20 uncertainty, inner adaptation only, inner and outer), and a
fixed-gain TECS tuned on the same nominal model, each flying an airspeed-only step, an
altitude-only step and both together.

The controller's design inputs are those of the thesis: the linear model printed in 6.4
(A, B), the trim of the nonlinear plant (28 m/s, 15000 ft) and k_th = 500 N / (m g). The plant
is ``plant_bridge.thesis_plants.uav_longitudinal`` (Eq 6.1 with the 6.4 coefficients and its
fitted parameters), Eq 6.20 switched on for the uncertain cases.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from companion.control.energy import (
    AdaptiveEnergyController,
    AirframeModel,
    ControllerParams,
    ControllerSwitches,
    Limits,
    LongitudinalInputs,
)
from companion.control.energy.fixed_tecs import FixedGainTECS, design_fixed_tecs
from mission.examples import save_figure
from plant_bridge.thesis_plants.uav_longitudinal import (
    FITTED_PARAMETERS,
    PRINTED_A,
    PRINTED_B,
    UAVLongitudinal,
    make_sampled_plant,
)

KEY = "tecs"
DT = 0.01
AIRSPEED_STEP_MPS = 2.0
ALTITUDE_STEP_M = 10.0
STEP_TIME_S = 10.0
DURATION_S = 60.0
# a run counts as diverged once it leaves this envelope (or the plant integration fails)
ENVELOPE = {"airspeed_mps": 15.0, "altitude_m": 300.0, "pitch_rad": math.radians(60.0)}

# 6.4's thrust model is linear, Delta T = 500 N delta_th; the example lets delta_th span +-1
# (the thesis states no limit). With a thrust floor at T = 0 (delta_th >= -0.14) the Eq 6.20
# term 0.12 du asks for more negative thrust than exists after an airspeed step, and the
# inner-only case runs away in airspeed (see the report).
THESIS_LIMITS = Limits(delta_th_min=-1.0, delta_th_max=1.0, delta_e_min=-0.5, delta_e_max=0.5)

CASES = {
    "nominal_clean": (False, ControllerSwitches(False, False)),
    "nominal_uncertain": (True, ControllerSwitches(False, False)),
    "inner_only": (True, ControllerSwitches(True, False)),
    "inner_outer": (True, ControllerSwitches(True, True)),
    "fixed_tecs": (False, None),
    "fixed_tecs_uncertain": (True, None),
    # case (iv) with IR-MRAC (chapter 3) as the inner adaptive element instead of Eq 6.8
    "inner_outer_ir_mrac": (True, ControllerSwitches(True, True)),
}
IR_MRAC_CASES = {"inner_outer_ir_mrac"}
STEPS = {
    "airspeed": (AIRSPEED_STEP_MPS, 0.0),
    "altitude": (0.0, ALTITUDE_STEP_M),
    "both": (AIRSPEED_STEP_MPS, ALTITUDE_STEP_M),
}


def airframe_model(uav: UAVLongitudinal | None = None,
                   limits: Limits = THESIS_LIMITS) -> AirframeModel:
    """The design inputs: the printed A, B of 6.4 about the plant's trim."""
    uav = uav or UAVLongitudinal(FITTED_PARAMETERS)
    t = uav.trim_point
    return AirframeModel(A=PRINTED_A, B=PRINTED_B, state_order=("u", "theta", "w", "q", "h"),
                         airspeed_mps=t.airspeed_mps, alpha_rad=t.alpha_trim,
                         theta_rad=float(t.x_trim[2]), altitude_m=t.altitude_m,
                         mass_kg=uav.params.mass_kg,
                         thrust_per_throttle_n=uav.params.thrust_per_throttle_n,
                         limits=limits)


def make_controller(case: str, model: AirframeModel, params: ControllerParams | None = None):
    _, switches = CASES[case]
    if switches is None:
        return FixedGainTECS(model, design_fixed_tecs(model, params or ControllerParams()))
    base = params or ControllerParams()
    sas = base.sas
    if case in IR_MRAC_CASES:
        sas = dataclasses.replace(sas, adaptive_element="ir_mrac")
    p = ControllerParams(sas=sas, flight_path=base.flight_path, energy=base.energy,
                         switches=switches, dt=base.dt)
    return AdaptiveEnergyController(model, p)


@dataclass
class Run:
    """Time histories of one flight (absolute values unless named *_cmd)."""

    t: list[float] = field(default_factory=list)
    airspeed: list[float] = field(default_factory=list)
    altitude: list[float] = field(default_factory=list)
    pitch: list[float] = field(default_factory=list)
    q: list[float] = field(default_factory=list)
    alpha: list[float] = field(default_factory=list)
    airspeed_cmd: list[float] = field(default_factory=list)
    altitude_cmd: list[float] = field(default_factory=list)
    throttle: list[float] = field(default_factory=list)
    elevator: list[float] = field(default_factory=list)
    internals: dict[str, list] = field(default_factory=dict)
    diverged: bool = False
    diverged_at_s: float | None = None

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: np.asarray(v) for k, v in self.__dict__.items() if isinstance(v, list)}


def simulate(case: str, step: str, duration_s: float = DURATION_S,
             params: ControllerParams | None = None, schedule=None,
             limits: Limits = THESIS_LIMITS, throttle_cap: float | None = None,
             thrust_lag_s: float = 0.0) -> Run:
    """Fly one case and one command step on the nonlinear UAV. ``schedule(t) -> (dV, dh)``
    overrides the step (commands relative to trim). ``throttle_cap`` clips the throttle the
    plant receives (an autopilot limit the controller learns of only from the applied value).
    ``thrust_lag_s`` puts a first-order lag (exact per sample) between the throttle and the
    thrust that the controller does not see (it is told the throttle it commanded, as an
    autopilot reports its servo output; an engine's lag, 6.4's model has none)."""
    if not (math.isfinite(thrust_lag_s) and thrust_lag_s >= 0.0):
        raise ValueError(f"thrust_lag_s must be >= 0, got {thrust_lag_s}")
    lag_a = math.exp(-DT / thrust_lag_s) if thrust_lag_s > 0.0 else 0.0
    thrust_th = 0.0
    uncertain, _ = CASES[case]
    uav = UAVLongitudinal(FITTED_PARAMETERS)
    model = airframe_model(uav, limits)
    ctrl = make_controller(case, model, params)
    plant = make_sampled_plant(FITTED_PARAMETERS, uav.trim_point, dt=DT, uncertainty=uncertain)
    V0, h0 = model.airspeed_mps, model.altitude_m
    dV, dh = STEPS[step]
    run = Run()
    applied = np.zeros(2)
    n = int(round(duration_s / DT))
    for k in range(n + 1):
        t = k * DT
        meas = plant.measurements()
        if schedule is not None:
            cV, ch = schedule(t)
        else:
            cV, ch = (dV, dh) if t >= STEP_TIME_S else (0.0, 0.0)
        inputs = LongitudinalInputs(
            airspeed_mps=meas["airspeed_mps"], altitude_m=meas["altitude_m"],
            climb_mps=meas["climb_mps"], pitch_rad=meas["pitch_rad"],
            pitch_rate_rps=meas["pitch_rate_rps"], alpha_rad=meas["alpha_rad"],
            throttle_applied=model.throttle_trim + applied[0],
            elevator_applied=model.elevator_trim + applied[1],
            airspeed_cmd_mps=V0 + cV, altitude_cmd_m=h0 + ch)
        out = ctrl.step(inputs)
        run.t.append(t)
        for name, key in (("airspeed", "airspeed_mps"), ("altitude", "altitude_m"),
                          ("pitch", "pitch_rad"), ("q", "pitch_rate_rps"), ("alpha", "alpha_rad")):
            getattr(run, name).append(meas[key])
        run.airspeed_cmd.append(V0 + cV)
        run.altitude_cmd.append(h0 + ch)
        run.throttle.append(out.throttle - model.throttle_trim)
        run.elevator.append(out.elevator - model.elevator_trim)
        for name, value in ctrl.internals().items():
            run.internals.setdefault(name, []).append(np.array(value, dtype=float))
        if (abs(meas["airspeed_mps"] - V0) > ENVELOPE["airspeed_mps"]
                or abs(meas["altitude_m"] - h0) > ENVELOPE["altitude_m"]
                or abs(meas["pitch_rad"]) > ENVELOPE["pitch_rad"]):
            run.diverged, run.diverged_at_s = True, t
            break
        if k == n:
            break
        try:
            d_th = out.throttle - model.throttle_trim
            if throttle_cap is not None:
                d_th = min(d_th, throttle_cap)
            thrust_th = lag_a * thrust_th + (1.0 - lag_a) * d_th
            plant.step(np.array([thrust_th, out.elevator - model.elevator_trim]))
        except (FloatingPointError, ValueError):
            run.diverged, run.diverged_at_s = True, t
            break
        applied = plant.applied_mean.copy()
        if lag_a:
            applied[0] = d_th  # the throttle, not the lagged thrust
    return run


def _after_step(run: Run) -> dict[str, np.ndarray]:
    a = run.arrays()
    keep = a["t"] >= STEP_TIME_S
    return {k: v[keep] for k, v in a.items() if v.shape[:1] == a["t"].shape}


def step_metrics(runs: dict[str, Run], V0: float, h0: float) -> dict:
    """results.json figures of one case from its three runs (module constants)."""
    diverged = any(r.diverged for r in runs.values())
    out: dict = {"diverged": diverged,
                 "diverged_at_s": {s: r.diverged_at_s for s, r in runs.items() if r.diverged}}
    if diverged:
        out.update(alt_excursion_m=math.inf, airspeed_excursion_mps=math.inf,
                   airspeed_rms_mps=math.inf, altitude_rms_m=math.inf)
        return out
    a_air, a_alt, a_both = (_after_step(runs[s]) for s in ("airspeed", "altitude", "both"))
    out["alt_excursion_m"] = float(np.max(np.abs(a_air["altitude"] - h0)))
    out["airspeed_excursion_mps"] = float(np.max(np.abs(a_alt["airspeed"] - V0)))
    # tracking error against the (step) command, in the combined step
    out["airspeed_rms_mps"] = float(np.sqrt(np.mean((a_both["airspeed"]
                                                     - a_both["airspeed_cmd"]) ** 2)))
    out["altitude_rms_m"] = float(np.sqrt(np.mean((a_both["altitude"]
                                                   - a_both["altitude_cmd"]) ** 2)))
    out["airspeed_overshoot_mps"] = float(np.max(a_air["airspeed"] - V0) - AIRSPEED_STEP_MPS)
    out["final_airspeed_error_mps"] = float(a_both["airspeed"][-1] - V0 - AIRSPEED_STEP_MPS)
    out["final_altitude_error_m"] = float(a_both["altitude"][-1] - h0 - ALTITUDE_STEP_M)
    return out


def run_cases(duration_s: float = DURATION_S, cases=None, progress=None) -> dict:
    """Every case and step; returns {case: {"runs": {step: Run}, "metrics": {...}}}."""
    model = airframe_model()
    out = {}
    for case in cases or CASES:
        runs = {step: simulate(case, step, duration_s) for step in STEPS}
        out[case] = {"runs": runs,
                     "metrics": step_metrics(runs, model.airspeed_mps, model.altitude_m)}
        if progress:
            m = out[case]["metrics"]
            progress(f"{case}: diverged={m['diverged']} alt_exc={m['alt_excursion_m']:.3g} m "
                     f"airspeed_exc={m['airspeed_excursion_mps']:.3g} m/s")
    return out


def _plot_case(case: str, runs: dict[str, Run], out_dir: Path) -> Path:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 3, figsize=(14, 11), sharex=True)
    for j, (step, run) in enumerate(runs.items()):
        a = run.arrays()
        t = a["t"]
        ax = axes[0, j]
        ax.plot(t, a["airspeed"] - 28.0, label="dV")
        ax.plot(t, a["airspeed_cmd"] - 28.0, "--", label="dV cmd")
        ax2 = ax.twinx()
        ax2.plot(t, a["altitude"] - a["altitude"][0], "C2", label="dh")
        ax2.plot(t, a["altitude_cmd"] - a["altitude"][0], "C2--", label="dh cmd")
        ax.set_title(f"{case}: {step} step" + (" (diverged)" if run.diverged else ""))
        ax.set_ylabel("dV (m/s)")
        ax2.set_ylabel("dh (m)")
        axes[1, j].plot(t, np.degrees(a["pitch"]), label="theta")
        axes[1, j].plot(t, np.degrees(a["alpha"]), label="alpha")
        axes[1, j].plot(t, np.degrees(a["q"]), label="q (deg/s)")
        if "theta_cmd" in run.internals:
            axes[1, j].plot(t, np.degrees(np.array(run.internals["theta_cmd"])), "--",
                            label="theta cmd")
        axes[1, j].set_ylabel("deg")
        axes[2, j].plot(t, a["throttle"], label="delta_th")
        axes[2, j].plot(t, a["elevator"], label="delta_e (rad)")
        for name in ("delta_th_adaptive", "delta_e_adaptive"):
            axes[2, j].plot(t, np.array(run.internals[name]), ":", label=name)
        if "Theta_outer" in run.internals:
            ax4 = axes[2, j].twinx()
            ax4.plot(t, np.array(run.internals["Theta_outer"]), lw=0.6)
            ax4.set_ylabel("outer Theta_hat")
        if "H_s" in run.internals:
            H = np.array(run.internals["H_s"])
            L = np.array(run.internals["L_s"])
            axes[3, j].plot(t, H - H[0], label="H_s")
            axes[3, j].plot(t, L - L[0], label="L_s")
            axes[3, j].plot(t, np.array(run.internals["H_s_ref"]) - H[0], "--", label="H_s ref")
            axes[3, j].plot(t, np.array(run.internals["L_s_ref"]) - L[0], "--", label="L_s ref")
            axes[3, j].set_ylabel("energy (m)")
            ax3 = axes[3, j].twinx()
            ax3.plot(t, np.array(run.internals["W_inner"]), lw=0.6)
            ax3.set_ylabel("inner W_hat")
        axes[3, j].set_xlabel("t (s)")
        for ax in axes[:, j]:
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=6, loc="upper right")
    path = out_dir / f"tecs_{case}.png"
    return save_figure(fig, path, dpi=80)


def run(ctx) -> object:
    from mission.examples.context import ExampleResult

    results = run_cases(DURATION_S, progress=ctx.progress)
    figures = {case: r["metrics"] for case, r in results.items()}
    ctrl = AdaptiveEnergyController(airframe_model())
    figures["design"] = ctrl.design_summary()
    try:
        from plant_bridge.thesis_plants.uav_fit import fitted_report
        fit = fitted_report()
        figures["plant_fit"] = fit.to_dict()
        fit_md = fit.to_markdown()
    except (ImportError, AttributeError) as exc:  # the plant's fit report is optional
        fit_md = f"(plant fit report unavailable: {exc})\n"
    plots = [_plot_case(case, r["runs"], ctx.out_dir) for case, r in results.items()]
    how = {
        "diverged": "the run left |dV| < 15 m/s, |dh| < 300 m, |theta| < 60 deg or the plant "
                    "integration failed, in any of the three steps",
        "alt_excursion_m": f"max |h - h0| after t = {STEP_TIME_S} s in the airspeed-only step "
                           f"(+{AIRSPEED_STEP_MPS} m/s)",
        "airspeed_excursion_mps": f"max |V - V0| after t = {STEP_TIME_S} s in the altitude-only "
                                  f"step (+{ALTITUDE_STEP_M} m)",
        "airspeed_rms_mps": "RMS of V - V_cmd after the step in the combined step",
        "altitude_rms_m": "RMS of h - h_cmd after the step in the combined step",
        "design": "gains and bandwidths computed by the design functions from the printed model",
    }
    lines = ["## tecs: adaptive energy-based longitudinal control (6.4)", "",
             f"Steps at t = {STEP_TIME_S} s: +{AIRSPEED_STEP_MPS} m/s, +{ALTITUDE_STEP_M} m, "
             f"both; {DURATION_S} s per run, 100 Hz, nonlinear UAV plant.", "",
             "| case | diverged | alt excursion (m) | airspeed excursion (m/s) | "
             "airspeed RMS (m/s) | altitude RMS (m) |", "| --- | --- | ---: | ---: | ---: | ---: |"]
    for case, r in results.items():
        m = r["metrics"]
        lines.append(f"| {case} | {m['diverged']} | {m['alt_excursion_m']:.3f} | "
                     f"{m['airspeed_excursion_mps']:.3f} | {m['airspeed_rms_mps']:.3f} | "
                     f"{m['altitude_rms_m']:.3f} |")
    dsg = figures["design"]
    lines += ["", f"Design (computed from the printed model): omega_sp,d {dsg['omega_sp_d']} rad/s "
              f"(airframe short period {dsg['omega_sp_airframe']:.2f}), zeta {dsg['zeta_sp_d']}, "
              f"K_sp {np.round(dsg['K_sp'], 3).tolist()}, k_r {dsg['k_r']:.3f}; flight path "
              f"K_p {dsg['fp_K_p']:.3f}, K_i {dsg['fp_K_i']:.3f} (zero on the slow pole "
              f"{dsg['fp_slow_pole']:.3f}, crossover {dsg['omega_gamma']} rad/s); omega_H = "
              f"omega_L = {dsg['omega_H']} rad/s, k_th {dsg['k_th']:.4f}; outer adaptation "
              f"gamma_o {dsg['gamma_o']}, nu_o {dsg['nu_o']} (rate "
              f"{dsg['outer_rate_rps']:.3g} /s, OCM corner {dsg['outer_ocm_corner_rps']:.3g} "
              "rad/s: EnergyParams' rule, corner about ten times omega_H).", "", fit_md]
    return ExampleResult(figures=figures, how=how, report_md="\n".join(lines), plots=plots)
