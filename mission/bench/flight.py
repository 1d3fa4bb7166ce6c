"""One benchmark flight: ``mission fly`` of a scenario over a transport, in lockstep or in real
time, and what it shows: the whole flight's real-time factor (start-up and frame-0 hold
included), the bridge's own loop (its summary line: frames flown with the companion answering
every frame, the hold excluded) and the companion's loop latency (telemetry receipt to override
sent, ``timing.json``); in real time also the same latency from the ATTITUDE datagram's
arrival (the kernel's receive stamp, the tlog's ``loop_us_ar``; None where the companion's
link had no such stamp), which also counts the time a datagram waited before the companion
read it."""

from __future__ import annotations

import json
import re
import tempfile
import time
from pathlib import Path

BRIDGE_SUMMARY = re.compile(
    r"(\d+) frames, ([\d.]+) s sim in ([\d.]+) s wall .*?held ([\d.]+) s")
"""plant-bridge's last line: frames, sim s, wall s, frame-0 hold s."""


class BenchError(RuntimeError):
    """A benchmark flight that did not give its figures: ``str(err)`` is the one line."""


def measure_flight(scenario: str | Path | None = None, law: str | None = None,
                   transport: str = "udp", realtime: bool = False,
                   companion_options: tuple[str, ...] = ()) -> dict[str, float]:
    """Fly once into a temporary folder (``companion_options``: more options of the
    companion's process, UDP only); the figures of the module docstring."""
    from ..fly import fly
    from ..scenario import load_scenario

    scn = load_scenario(scenario)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "flight"
        t0 = time.perf_counter()
        results = fly(scn.path, law, out, realtime, echo=False, transport=transport,
                      companion_options=companion_options)
        wall_total = time.perf_counter() - t0
        timing = json.loads((out / "timing.json").read_text())
        bridge = (out / "bridge.log").read_text()
        arrival = arrival_latency_us(out / "companion.tlog") if realtime else []
    m = BRIDGE_SUMMARY.search(bridge)
    if m is None:
        raise BenchError(f"plant-bridge's summary line not found in its log: {bridge[-200:]!r}")
    frames, sim_s, bridge_wall, held = (float(g) for g in m.groups())
    return {"scenario": scn.name, "law": results["law"], "transport": transport,
            "realtime": realtime, "companion_options": " ".join(companion_options),
            "sim_s": sim_s, "frames": frames,
            "flight_wall_s": timing["wall_s"], "fly_call_wall_s": wall_total,
            "flight_rtf": sim_s / timing["wall_s"],
            "bridge_rtf": sim_s / max(1e-9, bridge_wall - held), "held_s": held,
            "loop_us_median": timing["loop_us_median"], "loop_us_p99": timing["loop_us_p99"],
            "arrival_us_median": _quantile(arrival, 0.5),
            "arrival_us_p99": _quantile(arrival, 0.99)}


def arrival_latency_us(tlog: Path) -> list[float]:
    """The companion's per-frame latency from its ATTITUDE datagram's arrival (``loop_us_ar``
    of the tlog), sorted."""
    from ..fly.flight import COMPANION_SYSID
    from ..fly.tlog import tlog_messages

    return sorted(m.value for _, m in tlog_messages(tlog, (251,), fast_named=True)
                  if m.get_srcSystem() == COMPANION_SYSID and m.name == "loop_us_ar")


def _quantile(ordered: list[float], q: float) -> float | None:
    """The ``q`` quantile of sorted values as ``timing.json``'s (None if there are none)."""
    return round(ordered[min(len(ordered) - 1, int(q * len(ordered)))], 1) if ordered else None


def arrival_text(r: dict[str, float]) -> str:
    """The real-time flight's latency from the datagram's arrival, beside the receipt's."""
    if r["arrival_us_median"] is None:
        return ("latency from the datagram's arrival: not measured (the companion's link gave "
                "no kernel receive stamp)")
    return (f"latency from the datagram's arrival (kernel stamp): p50 "
            f"{r['arrival_us_median'] / 1000:.3f} ms, p99 {r['arrival_us_p99'] / 1000:.3f} ms "
            f"(from its read: p50 {r['loop_us_median'] / 1000:.3f}, p99 "
            f"{r['loop_us_p99'] / 1000:.3f} ms)")


def report_flight(r: dict[str, float]) -> str:
    clock = "real time" if r["realtime"] else "lockstep"
    if r["companion_options"]:
        clock += f" (companion {r['companion_options']})"
    return (f"mission fly {r['scenario']}/{r['law']} over {r['transport']} in {clock}: "
            f"{r['sim_s']:.0f} s sim in {r['flight_wall_s']:.1f} s wall (x{r['flight_rtf']:.1f} "
            f"real time, start-up and {r['held_s']:.1f} s frame-0 hold included; fly() call "
            f"{r['fly_call_wall_s']:.1f} s with the tlog analysis); bridge loop "
            f"x{r['bridge_rtf']:.1f}; companion loop latency median "
            f"{r['loop_us_median']:.0f} us, p99 {r['loop_us_p99']:.0f} us")
