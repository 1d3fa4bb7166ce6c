"""One self-contained HTML page and ``results.json``; both written under temporary names and
renamed at the very end, so a failed review never leaves a half-written report or destroys the
previous one.

The page holds plotly.js itself (inlined, ~4.7 MB: it works offline and loads nothing from the
network), the figures as JSON, the parameter table and the message browser (both filtered by a
search box; a click on a field plots it), and a script linking the time axes of every time
figure of one log: a zoom or pan on one sets the same range on the others.
"""

from __future__ import annotations

import html
import json
import math
import os
import tempfile
from pathlib import Path

from .analysis import Review
from .decimate import BROWSER_POINTS, PLOT_POINTS
from .flags import segment_flags
from .plots import comparison_figure, json_values, review_figures
from .segments import disagreements

MAX_EVENTS = 200  # rows of the page's event table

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
.plot{width:100%;margin:4px 0 14px}
input.search{font-size:13px;padding:3px 6px;width:320px;margin:4px 0}
.scroll{max-height:420px;overflow-y:auto;border:1px solid #eee}
button.field{font-size:11px;margin:1px;padding:0 4px;cursor:pointer}
button.field.on{background:#1f77b4;color:#fff}
tr.differs td{background:#fff3cd}
"""

SCRIPT = """
(function(){
function figs(){return Array.from(document.querySelectorAll('div.plot[data-fig]'));}
figs().forEach(function(div){
  var spec=JSON.parse(document.getElementById(div.dataset.fig).textContent);
  Plotly.newPlot(div,spec.data,spec.layout,{responsive:true,displaylogo:false});
});
var busy=false;
function linked(div){return figs().filter(function(d){
  return d!==div&&d.dataset.group&&d.dataset.group===div.dataset.group;});}
figs().forEach(function(div){
  if(!div.dataset.group)return;
  div.on('plotly_relayout',function(ev){
    if(busy)return;
    var upd=null;
    if(ev['xaxis.range[0]']!==undefined)upd={'xaxis.range':[ev['xaxis.range[0]'],ev['xaxis.range[1]']]};
    else if(ev['xaxis.range'])upd={'xaxis.range':ev['xaxis.range'].slice()};
    else if(ev['xaxis.autorange'])upd={'xaxis.autorange':true};
    if(!upd)return;
    busy=true;
    Promise.all(linked(div).map(function(d){return Plotly.relayout(d,upd);}))
      .then(function(){busy=false;},function(){busy=false;});
  });
});
document.querySelectorAll('input.search').forEach(function(box){
  box.addEventListener('input',function(){
    var q=box.value.toLowerCase();
    document.querySelectorAll('#'+box.dataset.table+' tr.row').forEach(function(tr){
      tr.style.display=tr.textContent.toLowerCase().indexOf(q)>=0?'':'none';});
  });
});
document.querySelectorAll('button.field').forEach(function(b){
  b.addEventListener('click',function(){
    var div=document.getElementById(b.dataset.plot);
    var data=JSON.parse(document.getElementById(b.dataset.src).textContent);
    var name=b.dataset.msg+'.'+b.dataset.field;
    var xy=data[b.dataset.msg][b.dataset.field];
    var idx=(div.data||[]).findIndex(function(t){return t.name===name;});
    if(idx>=0){Plotly.deleteTraces(div,idx);b.classList.remove('on');return;}
    b.classList.add('on');
    var tr={type:'scatter',mode:'lines',name:name,x:xy[0],y:xy[1],line:{width:1.2}};
    if(!div.data){Plotly.newPlot(div,[tr],{height:360,hovermode:'x unified',
      margin:{l:70,r:20,t:10,b:40},xaxis:{title:{text:'vehicle time (s)'}}},
      {responsive:true,displaylogo:false});}
    else{Plotly.addTraces(div,tr);}
  });
});
})();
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
        lat, dly = f.get("loop_us", {}), f.get("loop_delay_ms", {})
        rows.append([m["index"], f["frames"], f.get("rate_hz"), f.get("min_rate_hz"),
                     f.get("gaps"), f.get("missing_frames"), f.get("dropped_frames"),
                     lat.get("median"), lat.get("p95"), lat.get("p99"), lat.get("max"),
                     dly.get("link"), dly.get("act"), dly.get("tot"), dly.get("conf")])
    out += "<h3>Loop and frames</h3>" + _table(
        ["#", "ATTITUDE frames", "rate (Hz)", "slowest 2 s (Hz)", "gaps", "missing frames",
         "frames without override", "latency median (us)", "p95 (us)", "p99 (us)",
         "max (us)", "loop delay: link (ms)", "actuator (ms)", "total (ms)", "confidence"],
        rows)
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
    return ("<p class='note'>Shading: <span class='sw' style='background:#31a354;opacity:.4'>"
            "</span> companion engaged, other hues: autopilot, one per mode; red dashed "
            "lines: faults injected by the plant. Drag to zoom, double-click to reset: the "
            "time axes of this log's figures follow each other. Lines show at most "
            f"{PLOT_POINTS} points (minimum and maximum per bucket); the metrics use every "
            "sample.</p>")


class _Figures:
    """Figure JSON blocks and their divs, numbered across the page."""

    def __init__(self) -> None:
        self.n = 0

    def div(self, fig: dict, group: str | None) -> str:
        self.n += 1
        fid = f"fig{self.n}"
        data = json.dumps(fig, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
        grp = f" data-group='{group}'" if group else ""
        return (f"<div class='plot' id='{fid}-div' data-fig='{fid}'{grp}></div>"
                f"<script type='application/json' id='{fid}'>{data}</script>")


def _search(table_id: str, what: str) -> str:
    return (f"<input class='search' type='search' data-table='{table_id}' "
            f"placeholder='search {what}' aria-label='search {what}'>")


def parameter_section(review: Review, anchor: str) -> str:
    log = review.log
    if not log.params:
        return "<h3>Parameters</h3><p class='note'>The log holds no parameters.</p>"
    defaults = log.param_defaults
    rows = []
    differ = 0
    for name in sorted(log.params):
        value = log.params[name]
        default = defaults.get(name)
        d = default is not None and not math.isclose(value, default, rel_tol=1e-6,
                                                     abs_tol=1e-9)
        differ += d
        rows.append(f"<tr class='row{' differs' if d else ''}'><td class='l'>"
                    f"{html.escape(name)}</td><td>{value:.7g}</td><td>"
                    f"{'–' if default is None else f'{default:.7g}'}</td>"
                    f"<td class='l'>{'differs' if d else ''}</td></tr>")
    note = (f"{differ} of {len(defaults)} parameters with a logged default differ from it "
            "(highlighted)." if defaults else
            "This log holds no defaults (ArduPilot logs PARM.Default from 4.3; PX4 when "
            "SDLOG_PROFILE asks for them): differences cannot be shown.")
    tid = f"{anchor}-params"
    return (f"<h3>Parameters ({len(log.params)})</h3><p class='note'>{note}</p>"
            + _search(tid, "parameters") + f"<div class='scroll'><table id='{tid}'>"
            "<tr><th class='l'>name</th><th>value</th><th>default</th><th class='l'></th>"
            "</tr>" + "".join(rows) + "</table></div>")


def browser_section(review: Review, anchor: str) -> str:
    """Every message type with its count and rate; its numeric fields as buttons plotting
    them (from at most BROWSER_POINTS kept samples per field)."""
    log = review.log
    duration = max(log.t_end - log.t_start, 1e-9)
    tid, pid, sid = f"{anchor}-msgs", f"{anchor}-msgplot", f"{anchor}-msgdata"
    data = {}
    rows = []
    for name in sorted(log.counts):
        count = log.counts[name]
        fields = log.messages.get(name, {})
        data[name] = {f: [json_values(s.t, 9), json_values(s.v)] for f, s in fields.items()}
        buttons = "".join(
            f"<button class='field' data-plot='{pid}' data-src='{sid}' "
            f"data-msg='{html.escape(name)}' data-field='{html.escape(f)}'>"
            f"{html.escape(f)}</button>" for f in fields)
        rows.append(f"<tr class='row'><td class='l'>{html.escape(name)}</td><td>{count}</td>"
                    f"<td>{count / duration:.3g}</td><td class='l'>{buttons}</td></tr>")
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return (f"<h3>Messages ({len(log.counts)} types)</h3><p class='note'>Click a field to "
            f"plot it below (again to remove it); each field keeps at most {BROWSER_POINTS} "
            "samples, evenly spread, for this view.</p>" + _search(tid, "messages and fields")
            + f"<div class='scroll'><table id='{tid}'><tr><th class='l'>message</th>"
            "<th>count</th><th>rate (Hz)</th><th class='l'>fields</th></tr>" + "".join(rows)
            + f"</table></div><div class='plot' id='{pid}'></div>"
            f"<script type='application/json' id='{sid}'>{blob}</script>")


def all_warnings(review: Review) -> list[str]:
    """The log's own warnings (cut, garbage), the disagreements between the sources of truth
    and the segments out of the design's bounds."""
    out = list(review.log.warnings)
    out += [f"{d['t0_s']:.2f}-{d['t1_s']:.2f} s: {d['text']}"
            for d in disagreements(review.log)]
    return out + segment_flags(review.metrics, review.log.has("nv.engaged"))


def log_section(review: Review, anchor: str, name: str, figures: _Figures) -> str:
    log = review.log
    f = review.flight
    parts = [f"<h2 id='{anchor}'>{html.escape(name)}</h2>",
             f"<p class='note'>{html.escape(str(log.path))} — {log.kind}"
             f"{', ' + html.escape(log.vehicle) if log.vehicle else ''}, "
             f"{f['duration_s']:.1f} s of vehicle time, {sum(log.counts.values())} messages, "
             f"{len(review.segments)} segments, engaged {f['engaged_s']:.1f} s"
             f"{', truth ' + html.escape(str(review.truth.path)) if review.truth else ''}</p>"]
    parts += [f"<p class='warn'>{html.escape(w)}</p>" for w in all_warnings(review)]
    parts.append("<h3>Flight (mission.metrics)</h3>" + _table(
        ["bank RMS before fault (deg)", "after fault (deg)", "sideslip peak (deg)",
         "alt. excursion in airspeed step (m)", "airspeed excursion in altitude step (m/s)",
         "fault at (s)", "windows from"],
        [[f["bank_rms_before_deg"], f["bank_rms_after_deg"], f["sideslip_peak_deg"],
          f["alt_excursion_m"], f["airspeed_excursion_mps"], f["fault_t_s"],
          f["windows_from"]]], left=0))
    parts.append(_legend())
    for title, fig, linked in review_figures(review):
        parts.append(f"<h3>{html.escape(title)}</h3>" + figures.div(fig, anchor if linked
                                                                     else None))
    events = [[f"{e.t_s:.2f}", e.kind, e.text] for e in log.events][:MAX_EVENTS]
    if events:
        shown = (f" (the first {MAX_EVENTS} of {len(log.events)}; all in results.json)"
                 if len(log.events) > MAX_EVENTS else "")
        parts.append(f"<h3>Events{shown}</h3><div class='scroll'>"
                     + _table(["t (s)", "kind", "text"], events, left=3) + "</div>")
    parts.append(_segment_tables(review))
    parts.append(parameter_section(review, anchor))
    parts.append(browser_section(review, anchor))
    return "\n".join(parts)


COMPARE_ROWS = [
    ("duration (s)", "flight.duration_s"), ("engaged (s)", "flight.engaged_s"),
    ("bank RMS before fault (deg)", "flight.bank_rms_before_deg"),
    ("bank RMS after fault (deg)", "flight.bank_rms_after_deg"),
    ("sideslip peak (deg)", "flight.sideslip_peak_deg"),
    ("alt. excursion in airspeed step (m)", "flight.alt_excursion_m"),
    ("airspeed excursion in altitude step (m/s)", "flight.airspeed_excursion_mps"),
]


def comparison_section(reviews: list[Review], names: list[str], summaries: list[dict],
                       figures: _Figures) -> str:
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
    fig = comparison_figure(reviews, names)
    if fig is not None:
        parts.append("<h3>Overlay of all logs</h3>" + figures.div(fig, "compare"))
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
    """The run's label (folder / law from its results.json, else the file name), numbered
    when two are the same."""
    names = [r.run.label if r.run else r.log.path.name for r in reviews]
    if len(set(names)) < len(names):
        names = [f"{i + 1}: {n}" for i, n in enumerate(names)]
    return names


def render(reviews: list[Review]) -> tuple[str, dict]:
    """The page and the JSON document for one or several reviewed logs."""
    from plotly.offline import get_plotlyjs

    names = _names(reviews)
    figures = _Figures()
    results: dict = {"logs": []}
    sections = []
    for i, (review, name) in enumerate(zip(reviews, names, strict=True)):
        sections.append(log_section(review, f"log{i}", name, figures))
        results["logs"].append({
            "name": name, "path": str(review.log.path), "kind": review.log.kind,
            "vehicle": review.log.vehicle, "law": review.run.law if review.run else None,
            "truth": str(review.truth.path) if review.truth else None,
            "warnings": all_warnings(review), "messages": review.log.counts,
            "flight": review.flight,
            "disagreements": disagreements(review.log),
            "parameters": len(review.log.params),
            "summary": {"all": scope_summary(review, False),
                        "engaged": scope_summary(review, True)},
            "events": [{"t_s": round(e.t_s, 6), "kind": e.kind, "text": e.text}
                       for e in review.log.events],
            "segments": review.metrics,
            "figures": [title for title, _, _ in review_figures(review)]})
    nav = "".join(f"<a href='#log{i}'>{html.escape(n)}</a>" for i, n in enumerate(names))
    if len(reviews) > 1:
        sections.insert(0, comparison_section(reviews, names, results["logs"], figures))
        nav = "<a href='#compare'>comparison</a>" + nav
        results["comparison"] = {"names": names}
    title = "Flight review: " + ", ".join(names)
    page = (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            f"<meta name='viewport' content='width=device-width,initial-scale=1'>"
            f"<title>{html.escape(title)}</title><style>{CSS}</style>"
            f"<script>{get_plotlyjs()}</script></head><body>"
            f"<h1>{html.escape(title)}</h1><nav>{nav}</nav>" + "\n".join(sections)
            + f"<script>{SCRIPT}</script></body></html>")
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
