"""The report's figures as plotly.js figure specifications (``{"data": ..., "layout": ...}``),
drawn in the page by the plotly.js inlined there.

Time figures share one x axis per figure (stacked panels) and are linked across figures by the
page's script; each has a range slider and unified hover. Every time figure shades the flight
segments (engaged in green, autopilot in one hue per mode) and draws the plant's faults as red
dashed lines; segment and fault names are in the segment timeline's hover, never written over
a plot, so that no label can overlap another. Lines hold at most ``PLOT_POINTS`` points
(``decimate``: min/max per bucket).
"""

from __future__ import annotations

import math

import numpy as np

from .analysis import SIGNAL_LABEL, Review, surface_series
from .decimate import PLOT_POINTS, decimate
from .flightlog import FlightLog, Series
from .segments import disagreements, engagement_sources, fault_changes

MODE_HUES = ("#bdbdbd", "#9ecae1", "#fdae6b", "#bcbddc", "#fc9272", "#a1d99b", "#fdd0a2")
ENGAGED_HUE = "#31a354"
LOG_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2")
PANEL_PX = 170
MARGIN = {"l": 170, "r": 210, "t": 10, "b": 40}
"""One plot area width for every time figure (legend in the right margin), so that linked
figures line up."""
EARTH_RADIUS_M = 6371008.8
DEG = math.degrees(1.0)


def json_values(a: np.ndarray, digits: int = 6) -> list:
    """JSON-ready values: ``digits`` significant digits, NaN as null (a gap in the line)."""
    out = np.asarray(a, float)
    return [None if not math.isfinite(x) else float(f"{x:.{digits}g}") for x in out.tolist()]


def line(s: Series | None, name: str, scale: float = 1.0, **style) -> dict | None:
    if s is None or s.t.size == 0:
        return None
    t, v = decimate(s.t, s.v * scale, PLOT_POINTS)
    trace = {"type": "scatter", "mode": "lines", "name": name, "x": json_values(t, 9),
             "y": json_values(v), "line": {"width": 1.2, **style}}
    return trace


def mode_hues(review: Review) -> dict[str, str]:
    modes = dict.fromkeys(s.mode for s in review.segments)
    return {m: MODE_HUES[i % len(MODE_HUES)] for i, m in enumerate(modes)}


def _shapes(review: Review) -> list[dict]:
    hues = mode_hues(review)
    shapes = [{"type": "rect", "xref": "x", "yref": "paper", "x0": s.t0, "x1": s.t1, "y0": 0,
               "y1": 1, "fillcolor": ENGAGED_HUE if s.engaged else hues[s.mode],
               "opacity": 0.15, "line": {"width": 0}, "layer": "below"}
              for s in review.segments]
    shapes += [{"type": "line", "xref": "x", "yref": "paper", "x0": t, "x1": t, "y0": 0,
                "y1": 1, "line": {"color": "red", "dash": "dash", "width": 1}}
               for t, _, _ in fault_changes(review.log)]
    return shapes


def time_figure(review: Review | None, panels: list[tuple[str, list[dict | None]]],
                x_range: tuple[float, float] | None = None) -> dict | None:
    """Stacked panels on one time axis; panels without a trace are left out."""
    panels = [(y, [t for t in traces if t is not None]) for y, traces in panels]
    panels = [(y, traces) for y, traces in panels if traces]
    if not panels:
        return None
    n = len(panels)
    gap = 0.04
    height = (1.0 - gap * (n - 1)) / n
    layout: dict = {"height": PANEL_PX * n + 120, "margin": MARGIN,
                    "hovermode": "x unified", "showlegend": True,
                    "legend": {"orientation": "v", "x": 1.01, "xanchor": "left", "y": 1,
                               "font": {"size": 11}},
                    "xaxis": {"title": {"text": "vehicle time (s)"}, "rangeslider":
                              {"visible": True, "thickness": 0.06},
                              "anchor": "y" if n == 1 else f"y{n}"}}
    if x_range is not None:
        layout["xaxis"]["range"] = list(x_range)
    data = []
    for i, (ylabel, traces) in enumerate(panels):
        top = 1.0 - i * (height + gap)
        key = "yaxis" if i == 0 else f"yaxis{i + 1}"
        ref = "y" if i == 0 else f"y{i + 1}"
        layout[key] = {"title": {"text": ylabel, "font": {"size": 11}},
                       "domain": [max(top - height, 0.0), top], "anchor": "x"}
        for tr in traces:
            tr["yaxis"] = ref
            tr["xaxis"] = "x"
            tr.setdefault("legendgroup", ylabel)
            data.append(tr)
    if review is not None:
        layout["shapes"] = _shapes(review)
    return {"data": data, "layout": layout}


def timeline_figure(review: Review) -> dict:
    """One row per source of truth: HEARTBEAT / MODE modes, the per-frame engaged flag, the
    STATUSTEXT announcements, the review's segments, the disagreements and the faults; every
    bar's name is in its hover."""
    log = review.log
    hues = mode_hues(review)
    data: list[dict] = []

    def bars(row: str, spans: list[tuple[float, float, str, str]]) -> None:
        if not spans:
            return
        data.append({"type": "bar", "orientation": "h", "name": row, "showlegend": False,
                     "y": [row] * len(spans), "base": [a for a, _, _, _ in spans],
                     "x": [max(b - a, 1e-3) for a, b, _, _ in spans],
                     "marker": {"color": [c for _, _, _, c in spans]},
                     "hovertext": [f"{row}: {text} ({a:.2f}-{b:.2f} s)"
                                   for a, b, text, _ in spans], "hoverinfo": "text"})

    modes = log.modes or [(log.t_start, "unknown")]
    ends = [t for t, _ in modes[1:]] + [log.t_end]
    source = {"tlog": "HEARTBEAT mode", "bin": "MODE record", "ulog": "vehicle_status"}
    bars(source.get(log.kind, "mode"), [(t, e, m, hues.get(m, MODE_HUES[0]))
                                        for (t, m), e in zip(modes, ends, strict=True)])
    names = {"flag": "engaged flag (per frame)", "text": "STATUSTEXT"}
    for key, intervals in engagement_sources(log).items():
        bars(names[key], [(a, b, "engaged", ENGAGED_HUE) for a, b in intervals])
    bars("segments", [(s.t0, s.t1, f"{s.index}: {s.label}",
                       ENGAGED_HUE if s.engaged else hues[s.mode]) for s in review.segments])
    bars("disagreement", [(d["t0_s"], d["t1_s"], d["text"], "#d62728")
                          for d in disagreements(log)])
    faults = fault_changes(log)
    if faults:
        data.append({"type": "scatter", "mode": "markers", "name": "faults",
                     "showlegend": False, "y": ["faults"] * len(faults),
                     "x": [t for t, _, _ in faults],
                     "marker": {"symbol": "triangle-down", "size": 11, "color": "red"},
                     "hovertext": [f"{n}={v:g} at {t:.2f} s" for t, n, v in faults],
                     "hoverinfo": "text"})
    rows = len({d["y"][0] for d in data})
    layout = {"height": 60 + 28 * rows, "barmode": "overlay", "hovermode": "closest",
              "margin": {**MARGIN, "b": 30}, "showlegend": False,
              "xaxis": {"range": [log.t_start, log.t_end], "title": {"text": ""}},
              "yaxis": {"autorange": "reversed", "type": "category"}}
    return {"data": data, "layout": layout}


def tracking_figure(review: Review) -> dict | None:
    log, g = review.log, review.log.get
    bank = [line(g("roll"), "bank", DEG, color="black"),
            line(g("bank_ref"), "bank reference model", DEG, dash="dash"),
            line(g("bank_cmd"), "bank command", DEG, dash="dot")]
    if not log.has("bank_cmd"):
        bank.append(line(g("nav_roll"), "autopilot bank demand", DEG, dash="dot"))
    slip = [line(g("beta"), "sideslip", DEG, color="black"),
            line(g("beta_ref"), "sideslip reference model", DEG, dash="dash"),
            line(g("beta_cmd"), "sideslip command", DEG, dash="dot")]
    speed = [line(g("airspeed"), "airspeed", color="black"),
             line(g("airspeed_cmd"), "airspeed command", dash="dot")]
    return time_figure(review, [("bank (deg)", bank), ("sideslip (deg)", slip),
                                ("airspeed (m/s)", speed)])


def altitude_figure(review: Review) -> dict | None:
    """The altitude profile, one colour per mode (and the companion's command)."""
    alt = review.log.get("altitude")
    if alt is None:
        return None
    hues = mode_hues(review)
    traces: list[dict | None] = []
    for seg in review.segments:
        m = seg.mask(alt.t)
        if m.any():
            tr = line(Series(alt.t[m], alt.v[m]), seg.mode, color=hues[seg.mode], width=2)
            tr["legendgroup"] = tr["name"]
            tr["showlegend"] = seg.mode not in {s.mode for s in review.segments[:seg.index]}
            traces.append(tr)
    traces.append(line(review.log.get("altitude_cmd"), "altitude command", color="black",
                       dash="dot"))
    return time_figure(review, [("altitude (m)", traces)])


def actuator_figure(review: Review) -> dict | None:
    log = review.log
    surfaces = surface_series(log)
    lateral = [line(surfaces.get(n), n) for n in ("aileron", "elevator", "rudder")]
    throttle = [line(surfaces.get("throttle"), "throttle")]
    rates = [line(log.get(n), SIGNAL_LABEL[n], DEG) for n in ("p", "q", "r")]
    return time_figure(review, [("surface (norm.)", lateral), ("throttle (norm.)", throttle),
                                ("body rate (deg/s)", rates)])


def loop_figure(review: Review) -> dict | None:
    log = review.log
    t = log.frame_t
    interval = (line(Series(t[1:], np.diff(t) * 1e3), "ATTITUDE interval (ms)", color="black")
                if t.size > 1 else None)
    drops = None
    if log.frame_answered is not None:
        engaged = np.zeros(t.shape, bool)
        for seg in review.segments:
            if seg.engaged:
                engaged |= seg.mask(t)
        dropped = engaged & ~log.frame_answered
        if dropped.any():
            drops = {"type": "scatter", "mode": "markers", "name": "frame without override",
                     "x": json_values(t[dropped][:PLOT_POINTS], 9),
                     "y": [0.0] * int(min(dropped.sum(), PLOT_POINTS)),
                     "marker": {"color": "red", "symbol": "triangle-down", "size": 7}}
    return time_figure(review, [("latency (ms)", [line(log.get("nv.loop_us"),
                                                        "loop latency (ms)", 1e-3)]),
                                ("frame interval (ms)", [interval, drops])])


def adaptation_figure(review: Review) -> dict | None:
    g, truth = review.log.get, review.truth
    eff = [line(g("nv.lat_lam_a"), "aileron effectiveness (estimated)"),
           line(g("nv.lat_lam_r"), "rudder effectiveness (estimated)")]
    if truth is not None:
        for name, fault in (("aileron", "SIM_AIL_LOSS"), ("rudder", "SIM_RUD_LOSS")):
            s = truth.get(fault)
            if s is not None and np.any(s.v != 0):
                eff.append(line(Series(s.t, 1.0 - s.v), f"{name} effectiveness (true)",
                                dash="dot"))
    return time_figure(review, [
        ("weight norm", [line(g("W_norm"), "||W||")]),
        ("aileron uncertainty", [line(g("nv.lat_ua_ad"), "aileron estimate"),
                                 line(g("nv.lat_df_a"), "aileron filtered", dash="dash")]),
        ("rudder uncertainty", [line(g("nv.lat_ur_ad"), "rudder estimate"),
                                line(g("nv.lat_df_r"), "rudder filtered", dash="dash")]),
        ("effectiveness", eff)])


def truth_figure(review: Review) -> dict | None:
    truth = review.truth
    if truth is None:
        return None
    faults = [line(s, name) for name, s in truth.faults.items() if np.any(s.v != 0)]
    return time_figure(review, [
        ("sideslip (deg)", [line(review.log.get("beta"), "sideslip measured", DEG,
                                 color="black"),
                            line(truth.get("beta_rad"), "sideslip true", DEG, dash="dash")]),
        ("fault value", faults)])


def local_track(log: FlightLog) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(t, north m, east m) from the first fix (equirectangular about it: metres-exact over a
    flight's few km)."""
    lat, lon = log.get("lat"), log.get("lon")
    if lat is None or lon is None:
        return None
    ok = (np.abs(lat.v) > 1e-9) | (np.abs(lon.at(lat.t)) > 1e-9)  # no fix: 0, 0
    t, la = lat.t[ok], lat.v[ok]
    lo = lon.at(t)
    if t.size < 2:
        return None
    k = math.radians(1.0) * EARTH_RADIUS_M
    north = (la - la[0]) * k
    east = (lo - lo[0]) * k * math.cos(math.radians(la[0]))
    return t, north, east


def track_figure(review: Review) -> dict | None:
    track = local_track(review.log)
    if track is None:
        return None
    t, north, east = track
    hues = mode_hues(review)
    data, shown = [], set()
    for seg in review.segments:
        m = seg.mask(t)
        if not m.any():
            continue
        tt, n = decimate(t[m], north[m], PLOT_POINTS)
        e = np.interp(tt, t[m], east[m])
        data.append({"type": "scatter", "mode": "lines", "name": seg.mode,
                     "legendgroup": seg.mode, "showlegend": seg.mode not in shown,
                     "x": json_values(e), "y": json_values(n), "text": [f"{x:.1f} s" for x in tt],
                     "hovertemplate": "east %{x:.1f} m, north %{y:.1f} m, t %{text}",
                     "line": {"color": hues[seg.mode], "width": 2.5}})
        shown.add(seg.mode)
    data.append({"type": "scatter", "mode": "markers", "name": "first fix", "x": [0.0],
                 "y": [0.0], "marker": {"symbol": "circle-open", "size": 10,
                                        "color": "black"}})
    layout = {"height": 520, "margin": {"l": 70, "r": 20, "t": 10, "b": 50},
              "xaxis": {"title": {"text": "east (m)"}, "scaleanchor": "y"},
              "yaxis": {"title": {"text": "north (m)"}}, "hovermode": "closest"}
    return {"data": data, "layout": layout}


def spectrum_figure(review: Review, max_segments: int = 6) -> dict | None:
    data = []
    for seg in review.segments[:max_segments]:
        for sp in review.spectra.get(seg.index, []):
            top = float(np.max(sp.psd)) or 1.0
            keep = sp.f_hz > 0
            data.append({"type": "scatter", "mode": "lines", "x": json_values(sp.f_hz[keep]),
                         "y": json_values(sp.psd[keep] / top),
                         "name": f"{seg.index}: {SIGNAL_LABEL.get(sp.name, sp.name)}"
                                 + (f" ({sp.peak_hz:.1f} Hz)" if sp.oscillating else ""),
                         "legendgroup": str(seg.index), "line": {"width": 1}})
    if not data:
        return None
    layout = {"height": 420, "margin": {"l": 70, "r": 20, "t": 10, "b": 50},
              "xaxis": {"title": {"text": "frequency (Hz)"}},
              "yaxis": {"title": {"text": "PSD / max"}, "type": "log",
                        "range": [-8, 0.5]}, "hovermode": "closest"}
    return {"data": data, "layout": layout}


def review_figures(review: Review) -> list[tuple[str, dict, bool]]:
    """(title, figure, on the linked time axis) of one log, in page order."""
    out = [("Segments and sources of truth", timeline_figure(review), True)]
    for title, make, linked in (("Tracking", tracking_figure, True),
                                ("Altitude profile", altitude_figure, True),
                                ("Surfaces and body rates", actuator_figure, True),
                                ("Loop latency and frames", loop_figure, True),
                                ("Adaptation", adaptation_figure, True),
                                ("Truth: measured against true, faults in force",
                                 truth_figure, True),
                                ("Track (north/east from the first fix)", track_figure, False),
                                ("Spectra of surfaces and body rates (per segment)",
                                 spectrum_figure, False)):
        fig = make(review)
        if fig is not None:
            out.append((title, fig, linked))
    return out


def comparison_figure(reviews: list[Review], names: list[str]) -> dict | None:
    """Overlaid bank error, bank, airspeed, altitude and aileron of every log."""

    def bank_error(log: FlightLog) -> Series | None:
        roll = log.get("roll")
        ref = log.get("bank_ref") or log.get("bank_cmd") or log.get("nav_roll")
        return None if ref is None else Series(roll.t, (roll.v - ref.at(roll.t)) * DEG)

    picks = [("bank error (deg)", bank_error),
             ("bank (deg)", lambda log: _scaled(log.get("roll"), DEG)),
             ("airspeed (m/s)", lambda log: log.get("airspeed")),
             ("altitude (m)", lambda log: log.get("altitude")),
             ("aileron (norm.)", lambda log: surface_series(log).get("aileron"))]
    panels = []
    for ylabel, pick in picks:
        traces = []
        for i, (review, name) in enumerate(zip(reviews, names, strict=True)):
            tr = line(pick(review.log), f"{name}", color=LOG_COLORS[i % len(LOG_COLORS)])
            if tr is not None:
                tr["legendgroup"] = name
                tr["showlegend"] = not panels
            traces.append(tr)
        panels.append((ylabel, traces))
    return time_figure(None, panels)


def _scaled(s: Series | None, k: float) -> Series | None:
    return None if s is None else Series(s.t, s.v * k)
