"""A flight's results.json (what the flight determines: deterministic), timing.json (wall
time, real-time factor, loop latency: not) and the table printed for a person."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .flight import BaseFlight, FlyError
from .tlog import FlightRecord

if TYPE_CHECKING:
    from ..scenario import Scenario

RESULT_KEYS = ("bank_rms_before_deg", "bank_rms_after_deg", "sideslip_peak_deg",
               "alt_excursion_m", "airspeed_excursion_mps")
DISENGAGED = "companion: DISENGAGED: "
ENGAGED = "companion: ENGAGED"


def disengagements(events: list[tuple[float, str]], end_s: float) -> list[dict[str, object]]:
    """{t_s, reason} of each DISENGAGED before the scenario's end (the stop at the end, which
    the flight itself asks for, is not a disengagement)."""
    out: list[dict[str, object]] = []
    for t_s, text in events:
        if text.startswith(DISENGAGED):
            reason = text[len(DISENGAGED):]
            if reason == "stop requested" and t_s >= end_s - 1e-9:
                continue
            out.append({"t_s": round(t_s, 3), "reason": reason})
    return out


def _clean(value: float) -> float | None:
    """JSON has no NaN: a metric without samples is null."""
    return None if not math.isfinite(value) else round(float(value), 6)


def flight_results(scn: Scenario, law: str, rec: FlightRecord) -> dict[str, object]:
    """results.json: the metrics of ``mission.metrics`` plus what the flight was."""
    if rec.t_s.size == 0:
        raise FlyError("the tlog holds no vehicle ATTITUDE: the companion never heard the "
                       "vehicle")
    from ..metrics import flight_metrics

    metrics = flight_metrics(rec.t_s, rec.bank_deg, rec.bank_ref_deg, rec.sideslip_deg,
                             rec.airspeed_mps, rec.altitude_m, rec.engaged, scn.fault_t_s,
                             scn.airspeed_step, scn.altitude_step)
    engaged_at = [t for t, text in rec.events if text == ENGAGED]
    return {
        "scenario": scn.name,
        "law": law,
        **{k: _clean(metrics[k]) for k in RESULT_KEYS},
        "disengagements": disengagements(rec.events, scn.duration_s),
        "engaged_at_s": [round(t, 3) for t in engaged_at],
        "engaged_fraction": round(float(rec.engaged.mean()), 6),
        "vehicle_time_s": round(float(rec.t_s[-1]), 3),
        "frames": int(rec.t_s.size),
    }


def timing(flight: BaseFlight, rec: FlightRecord) -> dict[str, object]:
    loop = np.sort(rec.loop_us)
    sim_s = float(rec.t_s[-1]) if rec.t_s.size else 0.0

    def pct(q: float) -> float | None:
        return round(float(loop[min(loop.size - 1, int(q * loop.size))]), 1) if loop.size \
            else None

    return {"wall_s": round(flight.wall_s, 3), "sim_s": sim_s,
            "real_time_factor": round(sim_s / flight.wall_s, 3) if flight.wall_s else None,
            "clock": "realtime" if flight.realtime else "lockstep",
            "transport": flight.transport,
            "loop_us_median": pct(0.5), "loop_us_p99": pct(0.99),
            "loop_us_max": round(float(loop[-1]), 1) if loop.size else None,
            "tlog_messages": rec.messages}


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.3f}"
    if v is None:
        return "-"
    if isinstance(v, list):
        return str(len(v))
    return str(v)


def summary_table(results: dict[str, dict[str, object]]) -> str:
    """Metrics as rows, one column per flight (keyed by law)."""
    keys = [*RESULT_KEYS, "disengagements", "engaged_fraction"]
    laws = list(results)
    width = max(len(k) for k in keys) + 2
    cols = [max(10, len(law) + 2) for law in laws]
    lines = ["metric".ljust(width) + "".join(law.rjust(c) for law, c in zip(laws, cols,
                                                                              strict=True))]
    for k in keys:
        lines.append(k.ljust(width) + "".join(_fmt(results[law].get(k)).rjust(c)
                                              for law, c in zip(laws, cols, strict=True)))
    return "\n".join(lines)


def write_json(path: Path, data: object) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    tmp.replace(path)

