"""The report's figures (matplotlib, Agg), returned as base64 PNG so the page is one file.

Every time plot shades the flight segments (engaged in green, autopilot in grey, a new hue per
mode) and marks the plant's faults, as PX4 Flight Review and MAVExplorer do.
"""

from __future__ import annotations

import base64
import io
import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .analysis import SIGNAL_LABEL, Review, surface_series  # noqa: E402
from .logs import FlightLog, Series  # noqa: E402
from .segments import fault_changes  # noqa: E402

WIDTH_IN, DPI = 12.0, 100  # 1200 px: fits a 1366 px laptop screen beside the page margins
PANEL_IN = 2.2
MODE_HUES = ("#d9d9d9", "#c6dbef", "#fdd0a2", "#dadaeb", "#fcbba1", "#c7e9c0")
ENGAGED_HUE = "#a1d99b"
LOG_COLORS = ("C0", "C3", "C2", "C1", "C4", "C5", "C6", "C7")


def png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _shade(ax, review: Review, label: bool = False) -> None:
    modes = {m: i for i, m in enumerate(dict.fromkeys(s.mode for s in review.segments))}
    for seg in review.segments:
        hue = ENGAGED_HUE if seg.engaged else MODE_HUES[modes[seg.mode] % len(MODE_HUES)]
        ax.axvspan(seg.t0, seg.t1, color=hue, alpha=0.35, lw=0, zorder=0)
        if label:
            ax.text(seg.t0, 1.0, f" {seg.index}: {seg.label}", transform=ax.get_xaxis_transform(),
                    fontsize=7, va="bottom", ha="left", clip_on=False)
    for t, name, value in fault_changes(review.log):
        ax.axvline(t, color="red", ls="--", lw=1.0, zorder=1)
        if label:
            ax.text(t, 0.02, f" {name}={value:g}", color="red", fontsize=7,
                    transform=ax.get_xaxis_transform())


def _line(ax, s: Series | None, label: str, scale: float = 1.0, **kw) -> bool:
    if s is None or s.t.size == 0:
        return False
    ax.plot(s.t, s.v * scale, label=label, lw=kw.pop("lw", 1.0), **kw)
    return True


def _panels(review: Review, panels: list) -> str | None:
    """``panels``: (ylabel, draw(ax) -> bool) each; panels that draw nothing are left out."""
    drawn = [(y, d) for y, d in panels if d is not None]
    if not drawn:
        return None
    fig, axes = plt.subplots(len(drawn), 1, sharex=True,
                             figsize=(WIDTH_IN, PANEL_IN * len(drawn) + 0.4), squeeze=False)
    used = 0
    for i, (ylabel, draw) in enumerate(drawn):
        ax = axes[i, 0]
        if draw(ax):
            used += 1
        _shade(ax, review, label=(i == 0))
        ax.set_ylabel(ylabel, fontsize=9)
        ax.grid(alpha=0.3)
        ax.ticklabel_format(axis="y", useOffset=False, style="plain")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="upper right", ncol=4)
    axes[-1, 0].set_xlabel("vehicle time (s)")
    axes[0, 0].set_xlim(review.log.t_start, review.log.t_end)
    if not used:
        plt.close(fig)
        return None
    return png(fig)


def tracking_figures(review: Review) -> dict[str, str]:
    log = review.log
    g = log.get
    deg = math.degrees(1.0)

    def bank(ax):
        ok = _line(ax, g("roll"), "bank", deg, color="k")
        _line(ax, g("bank_ref"), "reference model", deg, color="C0", ls="--")
        _line(ax, g("bank_cmd"), "command", deg, color="C1", ls=":")
        if not log.has("bank_cmd"):
            _line(ax, g("nav_roll"), "autopilot demand", deg, color="C1", ls=":")
        return ok

    def slip(ax):
        ok = _line(ax, g("beta"), "sideslip", deg, color="k")
        _line(ax, g("beta_ref"), "reference model", deg, color="C0", ls="--")
        _line(ax, g("beta_cmd"), "command", deg, color="C1", ls=":")
        return ok

    def airspeed(ax):
        ok = _line(ax, g("airspeed"), "airspeed", color="k")
        _line(ax, g("airspeed_cmd"), "command", color="C1", ls=":")
        return ok

    def altitude(ax):
        ok = _line(ax, g("altitude"), "altitude", color="k")
        _line(ax, g("altitude_cmd"), "command", color="C1", ls=":")
        return ok

    out = {}
    fig = _panels(review, [("bank (deg)", bank), ("sideslip (deg)", slip)])
    if fig:
        out["Bank and sideslip tracking"] = fig
    fig = _panels(review, [("airspeed (m/s)", airspeed), ("altitude (m)", altitude)])
    if fig:
        out["Airspeed and altitude tracking"] = fig
    return out


def actuator_figures(review: Review) -> dict[str, str]:
    log = review.log
    surfaces = surface_series(log)
    deg = math.degrees(1.0)

    def lateral(ax):
        ok = False
        for name in ("aileron", "rudder", "elevator"):
            ok |= _line(ax, surfaces.get(name), name)
        ax.set_ylim(-1.05, 1.05)
        return ok

    def throttle(ax):
        ok = _line(ax, surfaces.get("throttle"), "throttle", color="C3")
        ax.set_ylim(-0.05, 1.05)
        return ok

    def rates(ax):
        ok = False
        for name in ("p", "q", "r"):
            ok |= _line(ax, log.get(name), SIGNAL_LABEL[name], deg)
        return ok

    out = {}
    fig = _panels(review, [("surface (norm.)", lateral), ("throttle", throttle),
                           ("body rate (deg/s)", rates)])
    if fig:
        out["Surfaces and body rates"] = fig
    return out


def loop_figure(review: Review) -> dict[str, str]:
    log = review.log
    if not log.has("nv.loop_us") and log.frame_answered is None:
        return {}

    def latency(ax):
        ok = _line(ax, log.get("nv.loop_us"), "loop latency", 1e-3, color="C4")
        ax.set_ylim(bottom=0.0)
        return ok

    def frames(ax):
        t = log.frame_t
        if t.size < 2:
            return False
        dt_ms = np.diff(t) * 1e3
        ax.plot(t[1:], dt_ms, lw=0.8, color="k", label="ATTITUDE interval")
        ax.set_ylim(-0.1 * np.median(dt_ms), max(2.0 * np.median(dt_ms), 1.1 * dt_ms.max()))
        if log.frame_answered is not None:
            engaged = np.zeros(t.shape, bool)
            for seg in review.segments:
                if seg.engaged:
                    engaged |= seg.mask(t)
            dropped = engaged & ~log.frame_answered
            if dropped.any():
                ax.plot(t[dropped], np.full(dropped.sum(), 0.0), "rv", ms=5,
                        label="frame without override")
        return True

    fig = _panels(review, [("latency (ms)", latency if log.has("nv.loop_us") else None),
                           ("frame interval (ms)", frames)])
    return {"Loop latency and frames": fig} if fig else {}


def adaptation_figure(review: Review) -> dict[str, str]:
    log = review.log
    g = log.get
    truth = review.truth

    def weights(ax):
        return _line(ax, g("W_norm"), "||W||", color="C2")

    def unc(axis: str):
        def draw(ax):
            ok = _line(ax, g(f"nv.lat_u{axis}_ad"), "estimate", color="C0")
            _line(ax, g(f"nv.lat_df_{axis}"), "filtered uncertainty", color="C3", ls="--")
            return ok
        return draw if log.has(f"nv.lat_u{axis}_ad") else None

    def effectiveness(ax):
        ok = _line(ax, g("nv.lat_lam_a"), "aileron (estimated)", color="C0")
        ok |= _line(ax, g("nv.lat_lam_r"), "rudder (estimated)", color="C1")
        if truth is not None:
            for name, fault, color in (("aileron", "SIM_AIL_LOSS", "C0"),
                                       ("rudder", "SIM_RUD_LOSS", "C1")):
                s = truth.get(fault)
                if s is not None and (ok or np.any(s.v != 0)):
                    ax.plot(s.t, 1.0 - s.v, color=color, ls=":", lw=1.5, label=f"{name} (true)")
                    ok = True
        return ok

    has_lambda = log.has("nv.lat_lam_a") or log.has("nv.lat_lam_r") or truth is not None
    fig = _panels(review, [("weight norm", weights if log.has("W_norm") else None),
                           ("aileron uncertainty", unc("a")), ("rudder uncertainty", unc("r")),
                           ("effectiveness", effectiveness if has_lambda else None)])
    return {"Adaptation": fig} if fig else {}


def truth_figure(review: Review) -> dict[str, str]:
    truth = review.truth
    if truth is None:
        return {}
    log = review.log
    deg = math.degrees(1.0)

    def slip(ax):
        ok = _line(ax, log.get("beta"), "measured (AOA_SSA)", deg, color="k")
        _line(ax, truth.get("beta_rad"), "true", deg, color="C3", ls="--")
        return ok

    def faults(ax):
        ok = False
        for name, s in truth.faults.items():
            if np.any(s.v != 0):
                ok |= _line(ax, s, name)
        return ok

    fig = _panels(review, [("sideslip (deg)", slip), ("fault value", faults)])
    return {"Truth: measured against true, faults in force": fig} if fig else {}


def spectrum_figure(review: Review, max_segments: int = 6) -> dict[str, str]:
    items = [(seg, review.spectra.get(seg.index, [])) for seg in review.segments]
    items = [(seg, sp) for seg, sp in items if sp][:max_segments]
    if not items:
        return {}
    cols = 2 if len(items) > 1 else 1
    rows = math.ceil(len(items) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(WIDTH_IN, 3.0 * rows), squeeze=False)
    for ax in axes.ravel()[len(items):]:
        ax.set_visible(False)
    for ax, (seg, spectra) in zip(axes.ravel(), items, strict=False):
        named = 0
        for sp in spectra:
            top = float(np.max(sp.psd)) or 1.0
            line, = ax.semilogy(sp.f_hz, sp.psd / top, lw=0.9,
                                label=SIGNAL_LABEL.get(sp.name, sp.name))
            if sp.oscillating:
                ax.annotate(f"{SIGNAL_LABEL.get(sp.name, sp.name)} {sp.peak_hz:.1f} Hz",
                            (sp.peak_hz, 1.0), color=line.get_color(), fontsize=8,
                            xytext=(4, -12 - 11 * named), textcoords="offset points")
                named += 1
        ax.set_ylim(1e-8, 3.0)  # eight decades below each signal's own peak
        ax.set_title(f"segment {seg.index}: {seg.label}", fontsize=9)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("PSD / max")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, ncol=3, loc="lower left")
    fig.tight_layout()
    return {"Spectra of surfaces and body rates (per segment)": png(fig)}


def review_figures(review: Review) -> dict[str, str]:
    out: dict[str, str] = {}
    for make in (tracking_figures, actuator_figures, loop_figure, adaptation_figure,
                 truth_figure, spectrum_figure):
        out.update(make(review))
    return out


# --- several logs ---------------------------------------------------------------------------

def comparison_figure(reviews: list[Review], names: list[str]) -> dict[str, str]:
    """Overlaid bank error, bank, airspeed, altitude and aileron of every log."""
    deg = math.degrees(1.0)
    panels = []

    def bank_error(log: FlightLog) -> Series | None:
        roll = log.get("roll")
        ref = log.get("bank_ref") or log.get("bank_cmd") or log.get("nav_roll")
        return None if ref is None else Series(roll.t, (roll.v - ref.at(roll.t)) * deg)

    panels = [("bank error (deg)", bank_error),
              ("bank (deg)", lambda log: _scaled(log.get("roll"), deg)),
              ("airspeed (m/s)", lambda log: log.get("airspeed")),
              ("altitude (m)", lambda log: log.get("altitude")),
              ("aileron (norm.)", lambda log: surface_series(log).get("aileron"))]
    fig, axes = plt.subplots(len(panels), 1, sharex=True,
                             figsize=(WIDTH_IN, PANEL_IN * len(panels) + 0.4), squeeze=False)
    for ax, (ylabel, pick) in zip(axes[:, 0], panels, strict=True):
        for i, (review, name) in enumerate(zip(reviews, names, strict=True)):
            s = pick(review.log)
            if s is not None:
                ax.plot(s.t, s.v, lw=1.0, color=LOG_COLORS[i % len(LOG_COLORS)], label=name)
            for t, _, _ in fault_changes(review.log):
                ax.axvline(t, color=LOG_COLORS[i % len(LOG_COLORS)], ls="--", lw=0.8)
        ax.set_ylabel(ylabel, fontsize=9)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("vehicle time (s)")
    return {"Overlay of all logs": png(fig)}


def _scaled(s: Series | None, k: float) -> Series | None:
    return None if s is None else Series(s.t, s.v * k)
