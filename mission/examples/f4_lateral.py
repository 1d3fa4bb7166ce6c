"""3.5 on the linear model: IR-MRAC (Eq 3.4) with the states + bias + RBF basis of 3.5.2 on
the F-4 Phantom II lateral model of 3.5.3-3.5.4, with a matched uncertainty of this project's
choosing (plant_bridge/thesis_plants/f4_lateral.py; the thesis flew X-Plane, whose
uncertainty is unknown). Successive +-30 deg bank maneuvers with zero sideslip; the nominal
law u = -K x (3.5.4, K as printed) alone for the first 70 s, IR-MRAC from 70 s (3.5.5).

Numbers of the text: Gamma = 2 I, gamma_m = 20, gamma_1 = 1, gamma_2 = 20 (Fig 3.8),
omega_f = 8 rad/s (3.5.4), 100 Hz; basis [x_1..x_6, 1, 16 kernels] with centers on the
2^4 grid over [-2, 2]^4 of (beta, p, r, phi) and unit width (3.5.2).

Choices where the text is silent (also in results.json under ``how``):

- Command: phi_cmd = +30 deg for 10 s, -30 deg for 10 s, repeated (period 20 s) from t = 0,
  beta_cmd = 0; 140 s. The command enters through the integrators only (K_r = 0, E_r = [0; I]).
- Q = I for P (Eq 2.3). Surfaces saturate at |u| = 1 (20 deg) in the plant; the law's filters
  see the saturated (applied) input.
- Switching on at 70 s: the IR-MRAC law is started at 70 s (its reference model, filters
  and integrals initialized there from the measured state, weights from zero), so nothing it
  computes before 70 s can leak into the control; before 70 s the nominal law flies.
- Metrics: bank and sideslip errors against the reference model x_r' = A_r x_r + E_r r_c
  (A_r = A - B K) run from rest at t = 0 for both phases. ``nominal_phase`` is the window
  10..70 s and ``adaptive_phase`` 80..140 s: equal length, the same command (both start 10 s
  into a phase, at the same point of the square wave), each excluding the first 10 s of its
  phase (the initial maneuver / the adaptation transient); the full phases 0..70 s and
  70..140 s are reported too.
- High-frequency content of the weights: over 80..140 s, the energy of the de-meaned weight
  histories above 2 Hz as a fraction of their total energy (all weights together, from the
  FFT); 2 Hz is four times the fastest oscillatory closed-loop mode (|lambda| = 3.2 rad/s,
  0.5 Hz; the one faster mode is a real pole at 18.6 rad/s) and far below the 50 Hz Nyquist
  rate.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from companion.control.bases import grid_centers, states_rbf_bias
from companion.control.design import Design
from companion.control.ir_mrac import IRMRAC, IRMRACGains
from companion.control.law import ReferenceModel
from companion.control.nominal import NominalLaw
from companion.control.registry import build_law
from mission.examples import save_figure
from mission.examples.context import ExampleContext, ExampleResult
from plant_bridge.thesis_plants.f4_lateral import (
    K_PRINTED,
    F4LateralPlant,
    f4_lateral_plant,
    saturate,
)

KEY = "f4_lateral"


@dataclass(frozen=True)
class F4Example:
    """The 3.5 example on the linear model (module docstring)."""

    plant: F4LateralPlant
    design: Design
    Gamma: float = 2.0
    gamma_m: float = 20.0
    gamma_1: float = 1.0
    gamma_2: float = 20.0
    omega_f: float = 8.0
    bank_deg: float = 30.0
    bank_period_s: float = 20.0
    t_switch: float = 70.0
    t_final: float = 140.0
    settle_s: float = 10.0
    hf_cutoff_hz: float = 2.0
    dt: float = 0.01
    notes: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not 0 < self.t_switch < self.t_final:
            raise ValueError(f"adaptation switch time {self.t_switch} must lie in "
                             f"(0, t_final = {self.t_final})")
        if self.settle_s < 0 or self.settle_s >= self.t_switch:
            raise ValueError(f"settle_s must be in [0, t_switch), got {self.settle_s}")

    def basis(self):
        return states_rbf_bias(6, grid_centers([-2.0] * 4, [2.0] * 4, 2), 1.0,
                               select=[0, 1, 2, 3])

    def make_adaptive(self) -> IRMRAC:
        gains = IRMRACGains(self.Gamma, self.gamma_1, self.gamma_2, self.gamma_m, self.omega_f)
        return build_law("ir_mrac", self.design, self.basis(), self.dt, gains)

    def command(self, t: float) -> np.ndarray:
        """[beta_cmd, phi_cmd] (rad)."""
        phase = t % self.bank_period_s
        phi = np.deg2rad(self.bank_deg) * (1.0 if phase < self.bank_period_s / 2 else -1.0)
        return np.array([0.0, phi])


def default_example(**overrides) -> F4Example:
    plant = f4_lateral_plant()
    design = Design(plant.A, plant.B, K_PRINTED, np.zeros((2, 2)), np.eye(6), E_r=plant.E_r)
    return F4Example(plant=plant, design=design, **overrides)


@dataclass
class F4Run:
    t: np.ndarray
    x: np.ndarray
    x_ref: np.ndarray
    r: np.ndarray
    u_cmd: np.ndarray
    u_applied: np.ndarray
    W_hat: np.ndarray  # (samples from t_switch, s, m)
    t_adapt: np.ndarray
    delta_f: np.ndarray
    delta_f_hat: np.ndarray
    delta_hat: np.ndarray
    delta_true: np.ndarray


def simulate(example: F4Example, t_final: float | None = None,
             t_switch: float | None = None) -> F4Run:
    """Nominal law until t_switch, IR-MRAC from t_switch (started there)."""
    t_final = example.t_final if t_final is None else float(t_final)
    t_switch = example.t_switch if t_switch is None else float(t_switch)
    if not 0 < t_switch < t_final:
        raise ValueError(f"need 0 < t_switch < t_final, got {t_switch}, {t_final}")
    dt = example.dt
    k_switch = int(round(t_switch / dt))
    steps = int(round(t_final / dt))
    sim = example.plant.plant(dt=dt)
    nominal = NominalLaw(example.design, dt)
    adaptive = example.make_adaptive()
    ref = ReferenceModel(example.design.A_r, example.design.B_r, dt)
    ref.reset(np.zeros(6))
    out: dict[str, list] = {k: [] for k in ("t", "x", "x_ref", "r", "u", "ua", "W", "ta",
                                            "df", "dfh", "dh", "dt")}
    u_applied = np.zeros(2)
    for k in range(steps + 1):
        t = k * dt
        r = example.command(t)
        x = sim.x.copy()
        if k < k_switch:
            u = nominal.step(x, r, u_applied)
        else:
            u = adaptive.step(x, r, u_applied)
            info = adaptive.internals()
            out["W"].append(info["W_hat"])
            out["ta"].append(t)
            out["df"].append(info["Delta_f"])
            out["dfh"].append(info["Delta_f_hat"])
            out["dh"].append(info["Delta_hat"])
        out["t"].append(t)
        out["x"].append(x)
        out["x_ref"].append(ref.x_r.copy())
        out["r"].append(r)
        out["u"].append(u.copy())
        out["dt"].append(example.plant.matched(x))
        if k == steps:
            out["ua"].append(saturate(u))
            break
        ref.advance(r)
        sim.step(np.concatenate([saturate(u), r]))
        u_applied = sim.applied_mean[:2]
        out["ua"].append(u_applied.copy())
    return F4Run(t=np.array(out["t"]), x=np.array(out["x"]), x_ref=np.array(out["x_ref"]),
                 r=np.array(out["r"]), u_cmd=np.array(out["u"]), u_applied=np.array(out["ua"]),
                 W_hat=np.array(out["W"]), t_adapt=np.array(out["ta"]),
                 delta_f=np.array(out["df"]), delta_f_hat=np.array(out["dfh"]),
                 delta_hat=np.array(out["dh"]), delta_true=np.array(out["dt"]))


def hf_power_fraction(t: np.ndarray, W: np.ndarray, cutoff_hz: float) -> float:
    """Energy of the de-meaned signals above ``cutoff_hz`` over their total energy."""
    if len(t) < 8:
        raise ValueError("too few samples for a spectrum")
    dt = float(t[1] - t[0])
    X = W.reshape(len(t), -1)
    X = X - X.mean(axis=0)
    spec = np.abs(np.fft.rfft(X, axis=0)) ** 2
    freq = np.fft.rfftfreq(len(t), dt)
    total = float(spec[1:].sum())
    return float(spec[freq > cutoff_hz].sum() / total) if total > 0 else 0.0


def _rms_deg(v: np.ndarray) -> float:
    return float(np.rad2deg(np.sqrt(np.mean(v**2))))


def figures_of(example: F4Example, run: F4Run, t_switch: float | None = None) -> dict:
    t_switch = example.t_switch if t_switch is None else t_switch
    t_end = run.t[-1]
    s = example.settle_s
    windows = {"nominal_phase": (s, t_switch), "adaptive_phase": (t_switch + s, t_end + 1e-9)}
    full = {"nominal_phase": (0.0, t_switch), "adaptive_phase": (t_switch, t_end + 1e-9)}
    e = run.x - run.x_ref

    def per(ws, f):
        return {name: f((run.t >= a) & (run.t < b)) for name, (a, b) in ws.items()}

    late = run.t_adapt >= t_switch + s
    W_late = run.W_hat[late]
    return {
        "bank_rms_deg": per(windows, lambda m: _rms_deg(e[m, 3])),
        "sideslip_rms_deg": per(windows, lambda m: _rms_deg(e[m, 0])),
        "sideslip_peak_deg": per(windows, lambda m: float(np.rad2deg(np.abs(run.x[m, 0]).max()))),
        "bank_max_error_deg": per(windows, lambda m: float(np.rad2deg(np.abs(e[m, 3]).max()))),
        "roll_rate_rms_error_dps": per(windows, lambda m: _rms_deg(e[m, 1])),
        "yaw_rate_rms_error_dps": per(windows, lambda m: _rms_deg(e[m, 2])),
        "bank_rms_deg_full_phase": per(full, lambda m: _rms_deg(e[m, 3])),
        "sideslip_rms_deg_full_phase": per(full, lambda m: _rms_deg(e[m, 0])),
        "weights_max_abs": float(np.abs(run.W_hat).max()),
        "weights_final_norm": float(np.linalg.norm(run.W_hat[-1])),
        "weights_hf_power_fraction": hf_power_fraction(run.t_adapt[late], W_late,
                                                       example.hf_cutoff_hz),
        "aileron_hf_power_fraction": per(windows, lambda m: hf_power_fraction(
            run.t[m], run.u_applied[m, :1], example.hf_cutoff_hz)),
        "max_abs_u": float(np.abs(run.u_cmd).max()),
        "windows_s": {k: [float(a), float(min(b, t_end))] for k, (a, b) in windows.items()},
    }


def _plots(example: F4Example, run: F4Run, out_dir: Path) -> list[Path]:
    import matplotlib.pyplot as plt

    paths: list[Path] = []

    def save(fig, name: str) -> None:
        paths.append(save_figure(fig, out_dir / f"{KEY}_{name}.png"))

    names = ("beta [deg]", "p [deg/s]", "r [deg/s]", "phi [deg]")
    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for i, ax in enumerate(axes):
        ax.plot(run.t, np.rad2deg(run.x_ref[:, i]), "k--", label="reference model")
        ax.plot(run.t, np.rad2deg(run.x[:, i]), label="plant")
        ax.axvline(example.t_switch, color="r", ls=":", label="adaptation on")
        ax.set_ylabel(names[i])
        ax.grid(True)
    axes[3].plot(run.t, np.rad2deg(run.r[:, 1]), "k:", lw=0.8, label="phi_cmd")
    axes[0].legend(loc="upper left", fontsize=7)
    axes[0].set_title("Fig 3.8 (linear model): state tracking, IR-MRAC on at "
                      f"{example.t_switch:g} s")
    axes[-1].set_xlabel("t [s]")
    save(fig, "tracking")

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for i, (ax, ch) in enumerate(zip(axes, ("aileron", "rudder"), strict=True)):
        ax.plot(run.t_adapt, run.delta_f[:, i], "k", label="Delta_f (Eq 2.14)")
        ax.plot(run.t_adapt, run.delta_hat[:, i], "--", label="Delta_hat = W_hat^T phi")
        ax.plot(run.t, run.delta_true[:, i], ":", lw=0.8, label="Delta (true)")
        ax.set_title(f"Fig 3.9: uncertainty, {ch} channel")
        ax.set_xlim(example.t_switch - 5, run.t[-1])
        ax.grid(True)
        ax.legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("t [s]")
    save(fig, "uncertainty")

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for i, (ax, ch) in enumerate(zip(axes, ("aileron", "rudder"), strict=True)):
        ax.plot(run.t_adapt, run.W_hat[:, :, i])
        ax.set_title(f"Fig 3.10: weights W_hat, {ch} column")
        ax.grid(True)
    axes[-1].set_xlabel("t [s]")
    save(fig, "weights")

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for i, (ax, ch) in enumerate(zip(axes, ("aileron", "rudder"), strict=True)):
        ax.plot(run.t, run.u_cmd[:, i], label="commanded")
        ax.plot(run.t, run.u_applied[:, i], "--", label="applied (saturated)")
        ax.axvline(example.t_switch, color="r", ls=":")
        ax.set_title(f"Fig 3.{11 + i}: {ch} (normalized, 1 = 20 deg)")
        ax.grid(True)
        ax.legend(loc="upper right", fontsize=7)
    axes[-1].set_xlabel("t [s]")
    save(fig, "controls")
    return paths


def run(ctx: ExampleContext) -> ExampleResult:
    example = default_example()
    sim = simulate(example)
    figures = figures_of(example, sim)
    b, sl = figures["bank_rms_deg"], figures["sideslip_rms_deg"]
    ctx.progress(f"bank RMS {b['nominal_phase']:.3f} -> {b['adaptive_phase']:.3f} deg, "
                 f"sideslip RMS {sl['nominal_phase']:.3f} -> {sl['adaptive_phase']:.3f} deg")
    figures["t_final_s"] = example.t_final
    how = {
        "bank_rms_deg": ("RMS of phi - phi_r (reference model from rest at 0 s) over 10..70 s "
                         "(nominal law) and 80..140 s (IR-MRAC, on at 70 s)"),
        "sideslip_rms_deg": "RMS of beta - beta_r over the same windows",
        "sideslip_peak_deg": "max |beta| over the same windows (zero sideslip commanded)",
        "bank_rms_deg_full_phase": "as bank_rms_deg over 0..70 s and 70..140 s",
        "weights_hf_power_fraction": ("energy above 2 Hz of the de-meaned weight histories "
                                      "over 80..140 s / their total energy (FFT, all weights)"),
        "aileron_hf_power_fraction": "the same measure for the applied aileron, per window",
        "command": ("phi_cmd +-30 deg square wave of 20 s period from 0 s, beta_cmd = 0, "
                    "140 s at 100 Hz; IR-MRAC Gamma = 2 I, gamma_m = 20, gamma_1 = 1, "
                    "gamma_2 = 20, omega_f = 8 rad/s, basis of 3.5.2, Q = I"),
        "uncertainty": ("matched, of this project's choosing (plant_bridge/thesis_plants/"
                        "f4_lateral.py): the X-Plane one is unknown"),
    }
    plots = _plots(example, sim, ctx.out_dir)
    rows = [("bank RMS error [deg]", "bank_rms_deg"), ("max bank error [deg]",
                                                       "bank_max_error_deg"),
            ("sideslip RMS error [deg]", "sideslip_rms_deg"),
            ("peak sideslip [deg]", "sideslip_peak_deg"),
            ("roll rate RMS error [deg/s]", "roll_rate_rms_error_dps"),
            ("yaw rate RMS error [deg/s]", "yaw_rate_rms_error_dps")]
    report = "\n".join([
        "## F-4 lateral IR-MRAC with an RBF basis, linear model (3.5)",
        "",
        f"Command and gains: {how['command']}. Uncertainty: {how['uncertainty']}.",
        "",
        "| figure | nominal (10..70 s) | IR-MRAC (80..140 s) |",
        "| --- | --- | --- |",
        *[f"| {label} | {figures[key]['nominal_phase']:.3f} | "
          f"{figures[key]['adaptive_phase']:.3f} |" for label, key in rows],
        "",
        f"Weights: max |W_hat| = {figures['weights_max_abs']:.3f}; energy above "
        f"{example.hf_cutoff_hz:g} Hz = {100 * figures['weights_hf_power_fraction']:.3g} % of "
        "the de-meaned weight energy over 80..140 s.",
        "",
        *[f"![{p.stem}]({p.name})" for p in plots],
    ])
    return ExampleResult(figures=figures, how=how, report_md=report, plots=plots)
