"""The plant's truth log (``plant-bridge --truth-log``): CSV, one row per frame, ``t_s`` the frame
time on the vehicle's clock, the true state (``roll_rad``, ``beta_rad``, ``airspeed_cas_mps``,
...) and every fault in force (``SIM_*``)."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import ReviewError
from .flightlog import Series

COMPARED = ("roll_rad", "beta_rad", "airspeed_cas_mps")
"""The true states the comparison reads (``plant-bridge --truth-log`` writes them all); a
truth log needs ``t_s`` and at least one of them or a fault column (``SIM_*``)."""


@dataclass
class TruthLog:
    path: Path
    columns: dict[str, Series]

    def get(self, name: str) -> Series | None:
        return self.columns.get(name)

    @property
    def faults(self) -> dict[str, Series]:
        return {k: s for k, s in self.columns.items() if k.startswith("SIM_")}

    def faults_at(self, t: float) -> dict[str, float]:
        """Faults in force (non-zero) at time t."""
        out = {}
        for name, s in self.faults.items():
            v = float(s.at(np.asarray([t]))[0])
            if math.isfinite(v) and v != 0.0:
                out[name] = v
        return out


def read_truth(path: str | Path) -> TruthLog:
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            reader = csv.DictReader(fh)
            fields = reader.fieldnames or []
            rows = list(reader)
    except OSError as exc:
        raise ReviewError(f"{path}: {exc.strerror or exc}") from None
    except (csv.Error, UnicodeDecodeError) as exc:
        raise ReviewError(f"{path}: not a CSV truth log ({exc})") from None
    usable = [c for c in fields if c in COMPARED or c.startswith("SIM_")]
    if "t_s" not in fields or not usable:
        shown = ", ".join(fields[:8]) + (", ..." if len(fields) > 8 else "") or "none"
        raise ReviewError(f"{path}: not a plant-bridge truth log: it needs t_s and one of "
                          f"{', '.join(COMPARED)} or SIM_* (it has {shown})")
    rows = [r for r in rows if all(r.get(f) not in (None, "") for f in fields)]  # cut last row
    if not rows:
        raise ReviewError(f"{path}: truth log has no complete rows")
    columns: dict[str, Series] = {}
    try:
        t = np.asarray([float(r["t_s"]) for r in rows])
    except (TypeError, ValueError):
        raise ReviewError(f"{path}: t_s column holds a non-number") from None
    for name in fields:
        if name == "t_s":
            continue
        try:
            v = np.asarray([float(r[name]) for r in rows])
        except (TypeError, ValueError):
            continue  # a text column (none today) or a truncated last row
        columns[name] = Series(t, v)
    return TruthLog(path, columns)
