"""One self-contained HTML page (inline CSS, figures as base64 PNG, no network resource) and
``results.json``; both written under temporary names and renamed at the very end, so a failed
review never leaves a half-written report or destroys the previous one."""

from __future__ import annotations

import html
import json
import os
import tempfile
from pathlib import Path

from .analysis import Review
from .plots import comparison_figure, review_figures

CSS = """
body{font:14px/1.4 system-ui,-apple-system,'Segoe UI',sans-serif;margin:0 auto;max-width:1300px;
padding:0 16px 40px;color:#222}
h1{font-size:22px;margin:18px 0 6px}h2{font-size:18px;margin:26px 0 8px;border-bottom:1px solid
#ccc}h3{font-size:15px;margin:18px 0 6px}
table{border-collapse:collapse;margin:6px 0 12px;font-size:12.5px}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:right;vertical-align:top}
th{background:#f2f2f2}td.l,th.l{text-align:left}
.wrap{overflow-x:auto;max-width:100%}
img{max-width:100%;height:auto;display:block;margin:6px 0 16px;border:1px solid #eee}
.warn{color:#a40000}.note{color:#555;font-size:12.5px}
.sw{display:inline-block;width:12px;height:12px;border:1px solid #999;vertical-align:middle}
nav a{margin-right:12px}
"""


def _fmt(v, digits: int = 3) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}g}" if abs(v) < 1e4 else f"{v:.0f}"
    return html.escape(str(v))


def _table(header: list[str], rows: list[list], left: int = 1) -> str:
    h = "".join(f"<th class='l'>{html.escape(c)}</th>" if i < left else
                f"<th>{html.escape(c)}</th>" for i, c in enumerate(header))
    body = "".join("<tr>" + "".join(
        f"<td class='l'>{_fmt(c)}</td>" if i < left else f"<td>{_fmt(c)}</td>"
        for i, c in enumerate(r)) + "</tr>" for r in rows)
    return f"<div class='wrap'><table><tr>{h}</tr>{body}</table></div>"


def _get(d: dict, path: str):
    for key in path.split("."):
        if not isinstance(d, dict):
            return None
        d = d.get(key)
    return d


SEGMENT_COLUMNS = [
    ("bank RMS (deg)", "tracking.bank_rms_deg"), ("bank max (deg)", "tracking.bank_max_deg"),
    ("sideslip RMS (deg)", "tracking.sideslip_rms_deg"),
    ("sideslip peak (deg)", "tracking.sideslip_peak_deg"),
    ("airspeed RMS (m/s)", "tracking.airspeed_rms_mps"),
    ("altitude RMS (m)", "tracking.altitude_rms_m"),
    ("alt. exc. in V step (m)", "tracking.alt_excursion_m"),
    ("V exc. in h step (m/s)", "tracking.airspeed_excursion_mps"),
]


def _segment_tables(review: Review) -> str:
    rows = [[m["index"], m["label"], m["t0_s"], m["t1_s"], m["duration_s"], m["start"],
             m["reference"]["bank"], m["reference"]["sideslip"]] for m in review.metrics]
    out = "<h3>Segments</h3>" + _table(
        ["#", "segment", "start (s)", "end (s)", "length (s)", "begins at", "bank against",
         "sideslip against"], rows, left=2)
    rows = [[m["index"]] + [_get(m, p) for _, p in SEGMENT_COLUMNS] for m in review.metrics]
    out += "<h3>Tracking and coupling</h3>" + _table(["#"] + [c for c, _ in SEGMENT_COLUMNS],
                                                      rows)
    rows = []
    for m in review.metrics:
        for name, s in m["surfaces"].items():
            osc = m["oscillation"]["signals"].get(name, {})
            rows.append([m["index"], name, s["rms_rate_per_s"], s["saturated_pct"], s["mean"],
                         osc.get("peak_hz"), osc.get("share"), osc.get("oscillating")])
        for name in ("p", "q", "r"):
            osc = m["oscillation"]["signals"].get(name)
            if osc:
                rows.append([m["index"], f"{name} rate", None, None, None, osc["peak_hz"],
                             osc["share"], osc["oscillating"]])
    out += "<h3>Surfaces and oscillation</h3>" + _table(
        ["#", "signal", "RMS rate (1/s)", "saturated (%)", "mean (norm.)", "dominant peak (Hz)",
         "peak power share", "oscillation"], rows, left=2)
    named = [f"segment {m['index']}: {', '.join(m['oscillation']['named_peaks'])}"
             for m in review.metrics if m["oscillation"]["named_peaks"]]
    out += ("<p class='warn'>Oscillation: " + html.escape("; ".join(named)) + "</p>" if named
            else "<p class='note'>No oscillation: no spectral peak stands 10x above its "
                 "surroundings with a tenth of the power above 0.2 Hz.</p>")
    rows = []
    for m in review.metrics:
        f = m["frames"]
        lat = f.get("loop_us", {})
        rows.append([m["index"], f["frames"], f.get("rate_hz"), f.get("gaps"),
                     f.get("missing_frames"), f.get("dropped_frames"), lat.get("median"),
                     lat.get("p95"), lat.get("p99"), lat.get("max")])
    out += "<h3>Loop and frames</h3>" + _table(
        ["#", "ATTITUDE frames", "rate (Hz)", "gaps", "missing frames", "frames without override",
         "latency median (us)", "p95 (us)", "p99 (us)", "max (us)"], rows)
    rows = []
    for m in review.metrics:
        a = m.get("adaptation")
        if not a:
            continue
        ua, ur = a.get("uncertainty_a", {}), a.get("uncertainty_r", {})
        rows.append([m["index"], a.get("W_norm_final"), a.get("W_norm_max"),
                     ua.get("rms_difference"), ua.get("correlation"), ur.get("rms_difference"),
                     ur.get("correlation"), ", ".join(a.get("effectiveness_text", [])) or None])
    if rows:
        out += "<h3>Adaptation</h3>" + _table(
            ["#", "||W|| final", "||W|| max", "aileron: estimate - filtered (RMS)",
             "correlation", "rudder: estimate - filtered (RMS)", "correlation",
             "effectiveness (Lambda_hat)"], rows)
        if not any(r[-1] for r in rows):
            out += ("<p class='note'>This law publishes no Lambda_hat (lat_lam_a, lat_lam_r): "
                    "no effectiveness estimate.</p>")
    rows = []
    for m in review.metrics:
        t = m.get("truth")
        if not t:
            continue
        a = m.get("adaptation", {})
        rows.append([m["index"], ", ".join(f"{k}={v:g}" for k, v in t["faults_in_force"].items())
                     or "none", t.get("true_effectiveness_aileron"),
                     a.get("effectiveness_aileron"), t.get("effectiveness_error_aileron"),
                     t.get("sideslip_measured_minus_true_rms_deg"),
                     t.get("bank_measured_minus_true_rms_deg"),
                     t.get("airspeed_measured_minus_true_rms_mps")])
    if rows:
        out += "<h3>Against the plant's truth</h3>" + _table(
            ["#", "faults in force", "aileron effectiveness (true)", "(estimated)", "error",
             "sideslip measured - true RMS (deg)", "bank (deg)", "airspeed (m/s)"], rows, left=2)
    return out


def _legend() -> str:
    return ("<p class='note'>Shading: <span class='sw' style='background:#a1d99b'></span> "
            "companion engaged, <span class='sw' style='background:#d9d9d9'></span> "
            "<span class='sw' style='background:#c6dbef'></span> autopilot (one hue per mode); "
            "red dashed lines: faults injected by the plant.</p>")


def log_section(review: Review, anchor: str, figures: dict[str, str]) -> str:
    log = review.log
    f = review.flight
    parts = [f"<h2 id='{anchor}'>{html.escape(log.path.name)}</h2>",
             f"<p class='note'>{html.escape(str(log.path))} — {log.kind}"
             f"{', ' + html.escape(log.vehicle) if log.vehicle else ''}, "
             f"{f['duration_s']:.1f} s of vehicle time, {sum(log.counts.values())} messages, "
             f"{len(review.segments)} segments, engaged {f['engaged_s']:.1f} s"
             f"{', truth ' + html.escape(str(review.truth.path)) if review.truth else ''}</p>"]
    parts += [f"<p class='warn'>{html.escape(w)}</p>" for w in log.warnings]
    parts.append("<h3>Flight (mission.metrics)</h3>" + _table(
        ["bank RMS before fault (deg)", "after fault (deg)", "sideslip peak (deg)",
         "alt. excursion in airspeed step (m)", "airspeed excursion in altitude step (m/s)",
         "fault at (s)"],
        [[f["bank_rms_before_deg"], f["bank_rms_after_deg"], f["sideslip_peak_deg"],
          f["alt_excursion_m"], f["airspeed_excursion_mps"], f["fault_t_s"]]], left=0))
    events = [[f"{e.t_s:.2f}", e.kind, e.text] for e in log.events][:60]
    if events:
        parts.append("<h3>Events</h3>" + _table(["t (s)", "kind", "text"], events, left=3))
    parts.append(_segment_tables(review))
    parts.append(_legend())
    for title, data in figures.items():
        parts.append(f"<h3>{html.escape(title)}</h3><img alt='{html.escape(title)}' "
                     f"src='data:image/png;base64,{data}'>")
    return "\n".join(parts)


COMPARE_ROWS = [
    ("duration (s)", "flight.duration_s"), ("engaged (s)", "flight.engaged_s"),
    ("bank RMS before fault (deg)", "flight.bank_rms_before_deg"),
    ("bank RMS after fault (deg)", "flight.bank_rms_after_deg"),
    ("sideslip peak (deg)", "flight.sideslip_peak_deg"),
    ("alt. excursion in airspeed step (m)", "flight.alt_excursion_m"),
    ("airspeed excursion in altitude step (m/s)", "flight.airspeed_excursion_mps"),
]


def _compare_value(summary: dict, path: str):
    return _get(summary, path)


def comparison_section(reviews: list[Review], names: list[str], summaries: list[dict]) -> str:
    rows = [[label] + [_get(s, path) for s in summaries] for label, path in COMPARE_ROWS]
    for scope in ("all", "engaged"):
        for label, key in (("bank RMS (deg)", "bank_rms_deg"),
                           ("sideslip RMS (deg)", "sideslip_rms_deg"),
                           ("airspeed RMS (m/s)", "airspeed_rms_mps"),
                           ("altitude RMS (m)", "altitude_rms_m"),
                           ("aileron RMS rate (1/s)", "aileron_rms_rate_per_s"),
                           ("aileron saturated (%)", "aileron_saturated_pct"),
                           ("rudder saturated (%)", "rudder_saturated_pct"),
                           ("frames without override", "dropped_frames"),
                           ("loop latency median (us)", "loop_us_median"),
                           ("||W|| final", "W_norm_final"), ("oscillations", "oscillations")):
            values = [s["summary"][scope].get(key) for s in summaries]
            if any(v is not None for v in values):
                rows.append([f"{label}, {'whole log' if scope == 'all' else 'engaged'}"]
                            + values)
    parts = ["<h2 id='compare'>Comparison</h2>",
             "<p class='note'>RMS values over several segments are combined as the RMS over "
             "their time; a dash: the log holds no such data.</p>",
             _table(["metric"] + names, rows)]
    for title, data in comparison_figure(reviews, names).items():
        parts.append(f"<h3>{html.escape(title)}</h3><img alt='{html.escape(title)}' "
                     f"src='data:image/png;base64,{data}'>")
    return "\n".join(parts)


def scope_summary(review: Review, engaged_only: bool) -> dict:
    """Aggregates over the segments (engaged ones only if asked), time-weighted: RMS as the RMS
    over the combined time, percentages as time fractions."""
    rows = [m for m in review.metrics if m["engaged"] or not engaged_only]
    out: dict = {}
    if not rows:
        return out
    w = [m["duration_s"] or 0.0 for m in rows]

    def combine(path: str, square: bool = False) -> float | None:
        pairs = [(v, wi) for v, wi in zip((_get(m, path) for m in rows), w, strict=True)
                 if v is not None]
        total = sum(wi for _, wi in pairs)
        if not pairs or not total:
            return None
        if square:
            return round((sum(v * v * wi for v, wi in pairs) / total) ** 0.5, 6)
        return round(sum(v * wi for v, wi in pairs) / total, 6)

    for key in ("bank_rms_deg", "sideslip_rms_deg", "airspeed_rms_mps", "altitude_rms_m"):
        out[key] = combine(f"tracking.{key}", square=True)
    out["aileron_rms_rate_per_s"] = combine("surfaces.aileron.rms_rate_per_s", square=True)
    out["aileron_saturated_pct"] = combine("surfaces.aileron.saturated_pct")
    out["rudder_saturated_pct"] = combine("surfaces.rudder.saturated_pct")
    drops = [m["frames"].get("dropped_frames") for m in rows]
    out["dropped_frames"] = sum(d for d in drops if d is not None) if any(
        d is not None for d in drops) else None
    out["loop_us_median"] = combine("frames.loop_us.median")
    norms = [_get(m, "adaptation.W_norm_final") for m in rows]
    out["W_norm_final"] = next((n for n in reversed(norms) if n is not None), None)
    named = sorted({p for m in rows for p in m["oscillation"]["named_peaks"]})
    out["oscillations"] = ", ".join(named) if named else "none"
    return out


def _names(reviews: list[Review]) -> list[str]:
    names = [r.log.path.name for r in reviews]
    if len(set(names)) < len(names):
        names = [f"{i + 1}: {n}" for i, n in enumerate(names)]
    return names


def render(reviews: list[Review]) -> tuple[str, dict]:
    """The page and the JSON document for one or several reviewed logs."""
    names = _names(reviews)
    results = {"logs": []}
    sections = []
    for i, (review, name) in enumerate(zip(reviews, names, strict=True)):
        figures = review_figures(review)
        sections.append(log_section(review, f"log{i}", figures))
        results["logs"].append({
            "name": name, "path": str(review.log.path), "kind": review.log.kind,
            "vehicle": review.log.vehicle, "truth": str(review.truth.path) if review.truth
            else None, "warnings": review.log.warnings, "messages": review.log.counts,
            "flight": review.flight,
            "summary": {"all": scope_summary(review, False),
                        "engaged": scope_summary(review, True)},
            "events": [{"t_s": round(e.t_s, 6), "kind": e.kind, "text": e.text}
                       for e in review.log.events],
            "segments": review.metrics, "figures": list(figures)})
    nav = "".join(f"<a href='#log{i}'>{html.escape(n)}</a>" for i, n in enumerate(names))
    if len(reviews) > 1:
        sections.insert(0, comparison_section(reviews, names, results["logs"]))
        nav = "<a href='#compare'>comparison</a>" + nav
        results["comparison"] = {"names": names}
    title = "Flight review: " + ", ".join(names)
    page = (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            f"<meta name='viewport' content='width=device-width,initial-scale=1'>"
            f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>"
            f"<h1>{html.escape(title)}</h1><nav>{nav}</nav>" + "\n".join(sections)
            + "</body></html>")
    return page, results


def write_outputs(out_dir: Path, page: str, results: dict) -> tuple[Path, Path]:
    """report.html and results.json, each through a temporary file renamed at the end."""
    out_dir.mkdir(parents=True, exist_ok=True)
    umask = os.umask(0)
    os.umask(umask)
    targets = {out_dir / "report.html": page,
               out_dir / "results.json": json.dumps(results, indent=1, allow_nan=False)}
    temps = []
    try:
        for target, text in targets.items():
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", dir=out_dir)
            temps.append((tmp, target))
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                fh.write(text)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a report is for reading
        for tmp, target in temps:
            os.replace(tmp, target)
    finally:
        for tmp, _ in temps:
            if os.path.exists(tmp):
                os.unlink(tmp)
    return out_dir / "report.html", out_dir / "results.json"
