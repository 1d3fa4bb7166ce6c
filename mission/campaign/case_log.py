"""``DIR/cases.csv``: one row per case, appended and flushed as each case ends."""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .cases import Case
from .spec import CampaignError


def _cell(results: dict[str, Any] | None, metric: str) -> str:
    if results is None:
        return ""
    v = results.get(metric)
    if metric == "disengagements":
        return str(len(v or []))
    return "" if v is None else repr(v)


class CaseLog:
    """``DIR/cases.csv``: the rows done so far; a row appended and flushed per case."""

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path, self.columns = path, list(columns)
        self.rows: dict[str, dict[str, str]] = {}
        if path.is_file():
            data = path.read_bytes()
            if data and not data.endswith(b"\n"):  # a row cut short by a kill: dropped
                with path.open("r+b") as f:
                    f.truncate(data.rfind(b"\n") + 1)
            with path.open(newline="") as f:
                reader = csv.DictReader(f)
                if reader.fieldnames and list(reader.fieldnames) != self.columns:
                    raise CampaignError(
                        f"{path}: its columns ({','.join(reader.fieldnames)}) are not this "
                        f"campaign's ({','.join(self.columns)}): use another --out")
                for row in reader:
                    if row.get("case_id") and None not in row.values():
                        self.rows[row["case_id"]] = row
        new = not path.is_file() or path.stat().st_size == 0
        self._file = path.open("a", newline="")
        self._writer = csv.DictWriter(self._file, self.columns)
        if new:
            self._writer.writeheader()
            self._file.flush()

    def append(self, row: dict[str, str]) -> None:
        self._writer.writerow(row)
        self._file.flush()
        self.rows[row["case_id"]] = row

    def close(self) -> None:
        self._file.close()


def columns_of(axes: Sequence[str], metrics: Sequence[str]) -> list[str]:
    return ["case_id", "index", "law", *axes, "plant_seed", *metrics, "status", "wall_s"]


def case_row(case: Case, axes: Sequence[str], metrics: Sequence[str],
             outcome: dict[str, Any]) -> dict[str, str]:
    row = {"case_id": case.case_id, "index": str(case.index), "law": case.law,
           "plant_seed": str(case.seed), "status": outcome["status"],
           "wall_s": repr(outcome["wall_s"])}
    row.update({a: repr(case.value(a)) for a in axes})
    row.update({m: _cell(outcome["results"], m) for m in metrics})
    return row

